//! The live view: the Foxglove SDK's WebSocket server on the log's channels, so that the
//! Foxglove app (desktop or web) shows a run while it runs, paced at a chosen speed.
//!
//! A client receives what is logged after it subscribes. So that a viewer sees a run from its
//! first sample, the caller can [`Live::wait_for_client`] before the first frame; a client that
//! subscribes to `/scene` later is sent the static scene (bodies, reference path) again.

use crate::error::LogError;
use crate::messages::PLOT_CHANNEL_ROBOTS;
pub use foxglove::websocket::Status;
use foxglove::websocket::{Capability, ChannelView, Client, ServerListener};
use foxglove::{Context, SinkId, WebSocketServer, WebSocketServerHandle};
use lf_sim::Scenario;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Where the live server listens by default (Foxglove's own default port).
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";

/// How long [`Live::wait_for_client`] waits after a client's first subscription for the
/// rest of them.
pub const SETTLE: Duration = Duration::from_millis(500);

/// How a run is shown live.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveOptions {
    /// Interface to bind, e.g. `127.0.0.1` (this machine only) or `0.0.0.0` (the network).
    pub host: String,
    /// TCP port; 0 picks a free one.
    pub port: u16,
    /// Simulated seconds per wall-clock second; `None` runs unpaced (as fast as it can).
    pub speed: Option<f64>,
}

impl LiveOptions {
    /// Parses `HOST:PORT` (or `:PORT`, or `PORT`) and a speed (`max` or a positive number).
    pub fn parse(addr: &str, speed: &str) -> Result<Self, LogError> {
        let bad = |why: &str| {
            LogError::Input(format!(
                "live address {addr}: {why} (expected HOST:PORT, e.g. {DEFAULT_ADDR})"
            ))
        };
        let (host, port) = match addr.rsplit_once(':') {
            Some((h, p)) => (if h.is_empty() { "127.0.0.1" } else { h }, p),
            None => ("127.0.0.1", addr),
        };
        let host = host.trim_start_matches('[').trim_end_matches(']');
        if host.is_empty() || host.contains(char::is_whitespace) {
            return Err(bad("no host"));
        }
        let port: u16 = port
            .parse()
            .map_err(|_| bad("the port is not a number from 0 to 65535"))?;
        Ok(Self {
            host: host.to_string(),
            port,
            speed: parse_speed(speed)?,
        })
    }
}

/// `max` (unpaced) or a positive, finite factor of real time.
pub fn parse_speed(speed: &str) -> Result<Option<f64>, LogError> {
    if speed.eq_ignore_ascii_case("max") {
        return Ok(None);
    }
    match speed.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(Some(x)),
        _ => Err(LogError::Input(format!(
            "speed: a positive number of simulated seconds per second, or max (got {speed})"
        ))),
    }
}

/// What the server's listener has seen.
#[derive(Default)]
struct Seen {
    subscriptions: AtomicUsize,
    /// Clients that subscribed to `/scene` and have not been sent the static scene yet.
    scene: Mutex<Vec<SinkId>>,
}

impl ServerListener for Seen {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        self.subscriptions.fetch_add(1, Ordering::SeqCst);
        if channel.topic() == "/scene"
            && let (Some(sink), Ok(mut pending)) = (client.sink_id(), self.scene.lock())
        {
            pending.push(sink);
        }
    }
}

/// A running live server (see the module's documentation).
pub struct Live {
    handle: Option<WebSocketServerHandle>,
    seen: Arc<Seen>,
    speed: Option<f64>,
    host: String,
    /// Wall time at simulated time 0, set by the first [`Live::pace`].
    start: Mutex<Option<Instant>>,
}

impl Live {
    /// Starts the server on `ctx`, the log's context: it advertises every channel of the log.
    pub(crate) fn start(
        ctx: &Arc<Context>,
        options: &LiveOptions,
        scenario: &Scenario,
    ) -> Result<Self, LogError> {
        let seen = Arc::new(Seen::default());
        // Each client has a queue of messages; a full queue drops the oldest. Unpaced, a run
        // arrives at once, so the queue holds the whole run (up to 2^18 messages).
        let per_frame = 4 + 6 * scenario.robots().min(PLOT_CHANNEL_ROBOTS);
        let backlog = match options.speed {
            Some(_) => (64 * per_frame).max(1024),
            None => (per_frame * (scenario.sample_count() + 1)).clamp(1024, 1 << 18),
        };
        let server = WebSocketServer::new()
            .name(format!("lf {}", scenario.name()))
            .bind(options.host.clone(), options.port)
            .context(ctx)
            .capabilities([Capability::Time])
            .message_backlog_size(backlog)
            .listener(Arc::clone(&seen) as Arc<dyn ServerListener>);
        let handle = server.start_blocking().map_err(|e| {
            LogError::Input(format!(
                "live address {}:{}: cannot start the server: {e}",
                options.host, options.port
            ))
        })?;
        Ok(Self {
            handle: Some(handle),
            seen,
            speed: options.speed,
            host: options.host.clone(),
            start: Mutex::new(None),
        })
    }

    /// The port it listens on (the one asked for, or the one picked for port 0).
    pub fn port(&self) -> u16 {
        self.handle.as_ref().map_or(0, |h| h.port())
    }

    /// `ws://HOST:PORT`, what Foxglove's "Open connection" asks for.
    pub fn ws_url(&self) -> String {
        let host = if self.host.contains(':') {
            format!("[{}]", self.host)
        } else {
            self.host.clone()
        };
        format!("ws://{host}:{}", self.port())
    }

    /// The link that opens the Foxglove app (web) on this server.
    pub fn app_url(&self) -> String {
        foxglove::AppUrl::new()
            .with_websocket(self.ws_url())
            .to_string()
    }

    /// Clients connected now.
    pub fn clients(&self) -> usize {
        self.handle.as_ref().map_or(0, |h| h.client_count())
    }

    /// Waits until a client has subscribed to a channel, and then [`SETTLE`] more for the rest
    /// of its subscriptions (the app subscribes panel by panel). Returns false if `stop` said
    /// to give up first (checked every 20 ms).
    pub fn wait_for_client(&self, stop: &mut dyn FnMut() -> bool) -> bool {
        while self.seen.subscriptions.load(Ordering::SeqCst) == 0 {
            if stop() {
                return false;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let until = Instant::now() + SETTLE;
        while Instant::now() < until {
            if stop() {
                return false;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        true
    }

    /// Sleeps until simulated time `t` is due at the chosen speed (at once when unpaced, and
    /// for the first frame, which starts the clock). Returns false if `stop` said to give up
    /// (checked every 20 ms of the wait).
    pub fn pace(&self, t: f64, stop: &mut dyn FnMut() -> bool) -> bool {
        let Some(speed) = self.speed else {
            return true;
        };
        // A pace no clock can wait for (a speed of 1e-300) is waited for 136 years at most.
        let offset = Duration::try_from_secs_f64((t / speed).max(0.0))
            .unwrap_or(Duration::from_secs(1 << 32))
            .min(Duration::from_secs(1 << 32));
        let start = {
            let Ok(mut start) = self.start.lock() else {
                return true;
            };
            *start.get_or_insert_with(|| Instant::now() - offset)
        };
        let due = start + offset;
        loop {
            let now = Instant::now();
            if now >= due {
                return true;
            }
            if stop() {
                return false;
            }
            std::thread::sleep((due - now).min(Duration::from_millis(20)));
        }
    }

    /// Shows `status` in the connected apps (their problems list): how the run ended, say.
    pub fn publish_status(&self, status: Status) {
        if let Some(h) = &self.handle {
            h.publish_status(status);
        }
    }

    /// Clients to send the static scene to (each once).
    pub(crate) fn new_scene_subscribers(&self) -> Vec<SinkId> {
        self.seen
            .scene
            .lock()
            .map(|mut v| std::mem::take(&mut *v))
            .unwrap_or_default()
    }

    /// Tells the clients the current (simulated) time, for the app's clock.
    pub(crate) fn broadcast_time(&self, nanos: u64) {
        if let Some(h) = &self.handle {
            h.broadcast_time(nanos);
        }
    }

    /// Stops the server: with clients connected, after half a second for the messages still
    /// queued to them to go out (an unpaced run is logged faster than a socket sends it).
    pub fn stop(mut self) {
        if let Some(h) = self.handle.take() {
            if h.client_count() > 0 {
                std::thread::sleep(Duration::from_millis(500));
            }
            h.stop().wait_blocking();
        }
    }
}

impl Drop for Live {
    fn drop(&mut self) {
        if let Some(h) = self.handle.take() {
            h.stop().wait_blocking();
        }
    }
}
