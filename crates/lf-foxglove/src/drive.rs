//! The log of a real-time run (`lf drive`, `lf.drive`): every tick the law ran goes to the
//! summary and to the channels of `lf run` (the measured poses as the only poses), and every
//! tick to the drive's own channels: `/drive/timing`, `/drive/control` (what `lf replay`
//! recomputes) and `/drive/links` (what each robot's command sink recorded: the bytes its
//! link was sent).

use crate::log::{Extra, McapLog};
use crate::messages::{DriveControl, DriveLinks, DriveTiming, LinkBytes};
use lf_control::{Observer, Sample, Scenario, Stop, TickTiming};
use lf_sim::{Summarizer, Summary};
use std::io::{Seek, Write};
use std::time::Duration;

/// A drive's observer: its summary and, if asked, its log.
pub struct DriveLog<W: Write + Seek + Send + 'static> {
    summarizer: Summarizer,
    log: Option<McapLog<W>>,
    channels: Option<(Extra<DriveTiming>, Extra<DriveControl>, Extra<DriveLinks>)>,
    names: Vec<String>,
    period_secs: f64,
    failure: Option<String>,
}

impl<W: Write + Seek + Send + 'static> DriveLog<W> {
    /// The summary of `scenario`'s run, and `log` if given.
    pub fn new(scenario: &Scenario, log: Option<McapLog<W>>) -> Self {
        let channels = log.as_ref().map(|l| {
            (
                l.channel("/drive/timing"),
                l.channel("/drive/control"),
                l.channel("/drive/links"),
            )
        });
        Self {
            summarizer: Summarizer::of_measured(scenario),
            log,
            channels,
            names: scenario.names.clone(),
            period_secs: scenario.period_secs,
            failure: None,
        }
    }

    /// The summary (from the measured poses, as it says) and the log finished with it; the
    /// log's first write error, if one happened.
    pub fn finish(
        self,
        stop: Option<Stop>,
        interrupted: Option<&'static str>,
    ) -> (Summary, Option<String>) {
        let Self {
            summarizer,
            log,
            mut failure,
            ..
        } = self;
        let mut summary = summarizer.finish(stop);
        summary.interrupted = interrupted;
        if let Some(log) = log
            && let Err(e) = log.finish(&summary)
        {
            failure.get_or_insert(e.to_string());
        }
        (summary, failure)
    }
}

impl<W: Write + Seek + Send + 'static> Observer for DriveLog<W> {
    fn control(&mut self, sample: &Sample<'_>, timing: &TickTiming, _: &[Vec<u8>]) {
        self.summarizer.push(sample);
        let (Some(log), Some((_, control, _))) = (self.log.as_mut(), self.channels.as_ref()) else {
            return;
        };
        if let Err(e) = log.write(sample) {
            self.failure.get_or_insert(e.to_string());
        }
        let message = DriveControl {
            k: timing.k,
            t: sample.t,
            measured: sample
                .measured
                .iter()
                .flat_map(|p| [p.x, p.y, p.theta])
                .collect(),
            commands: sample
                .commands
                .iter()
                .flat_map(|u| [u.twist.vx, u.twist.vy, u.twist.omega])
                .collect(),
        };
        log.log(control, &message, sample.t);
    }

    fn tick(&mut self, timing: &TickTiming, records: &[Vec<u8>]) {
        let (Some(log), Some((time, _, links))) = (self.log.as_mut(), self.channels.as_ref())
        else {
            return;
        };
        let t = timing.k as f64 * self.period_secs;
        let us = |d: Duration| d.as_secs_f64() * 1e6;
        log.log(
            time,
            &DriveTiming {
                k: timing.k,
                // The stamp's low 32 bits: Vicon's frame number.
                frame: timing.stamp as u32,
                lateness_us: us(timing.lateness),
                latency_us: us(timing.latency),
                pose_age_ms: us(timing.pose_age) / 1e3,
                missed: timing.missed,
                stale: timing.stale,
                dropped_malformed: timing.counts.malformed,
                dropped_foreign: timing.counts.foreign,
                dropped_old: timing.counts.old,
                dropped_incomplete: timing.counts.incomplete,
                dropped_implausible: timing.counts.implausible,
                dropped_future: timing.counts.future,
            },
            t,
        );
        let message = DriveLinks {
            k: timing.k,
            links: self
                .names
                .iter()
                .zip(records)
                .map(|(robot, bytes)| LinkBytes {
                    robot: robot.clone(),
                    bytes: bytes::Bytes::copy_from_slice(bytes),
                })
                .collect(),
        };
        log.log(links, &message, t);
    }
}
