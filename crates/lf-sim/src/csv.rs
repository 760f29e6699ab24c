//! The CSV logs: the wide format for the paper's pair (one row per sample) and the long format of docs/scenarios.md
//! for a formation (one row per robot and sample), full precision.

use crate::scenario::Scenario;
use lf_control::{PairSample, Sample};
use std::io::{self, Write};

/// The columns, in order (docs/scenarios.md).
pub const COLUMNS: [&str; 18] = [
    "t", "x_l", "y_l", "theta_l", "x_f", "y_f", "theta_f", "d", "alpha", "e_d", "e_alpha",
    "e_theta", "vx_l", "vy_l", "w_l", "vx_f", "vy_f", "w_f",
];

/// One sample's values in the order of [`COLUMNS`].
pub fn row(s: &PairSample) -> [f64; 18] {
    let (l, f, u, v) = (s.leader, s.follower, s.u_leader, s.u_follower);
    [
        s.t,
        l.x,
        l.y,
        l.theta,
        f.x,
        f.y,
        f.theta,
        s.eta.distance,
        s.eta.alpha,
        s.error.distance,
        s.error.alpha,
        s.error.theta_f,
        u.vx,
        u.vy,
        u.omega,
        v.vx,
        v.vy,
        v.omega,
    ]
}

/// A CSV log written one sample at a time. Floats use Rust's shortest representation that
/// reads back to the same bits (`{:?}`), so the file is exact. Hand-written rather than the
/// `csv` crate: one fixed header of plain floats needs no quoting or escaping.
pub struct CsvWriter<W: Write> {
    out: W,
}

impl<W: Write> CsvWriter<W> {
    /// Starts the file with its header.
    pub fn new(mut out: W) -> io::Result<Self> {
        writeln!(out, "{}", COLUMNS.join(","))?;
        Ok(Self { out })
    }

    /// Writes one sample's row.
    pub fn write(&mut self, s: &PairSample) -> io::Result<()> {
        for (i, v) in row(s).iter().enumerate() {
            if i > 0 {
                self.out.write_all(b",")?;
            }
            write!(self.out, "{v:?}")?;
        }
        self.out.write_all(b"\n")
    }

    /// Flushes the file.
    pub fn finish(mut self) -> io::Result<()> {
        self.out.flush()
    }
}

/// Writes the header and every sample.
pub fn write_csv<W: Write>(out: W, samples: &[PairSample]) -> io::Result<()> {
    let mut csv = CsvWriter::new(out)?;
    for s in samples {
        csv.write(s)?;
    }
    csv.finish()
}

/// The columns of the long format (docs/formations.md), in order.
pub const LONG_COLUMNS: [&str; 14] = [
    "t", "robot", "follows", "x", "y", "theta", "d", "alpha", "e_d", "e_alpha", "e_theta", "vx",
    "vy", "w",
];

/// The long CSV (docs/scenarios.md) written one frame at a time: a row per robot, in index order, the
/// leader's edge fields (and `follows`) empty.
pub struct LongCsvWriter<W: Write> {
    out: W,
    names: Vec<String>,
    parents: Vec<usize>,
}

impl<W: Write> LongCsvWriter<W> {
    /// Starts the file with its header.
    pub fn new(mut out: W, scenario: &Scenario) -> io::Result<Self> {
        writeln!(out, "{}", LONG_COLUMNS.join(","))?;
        Ok(Self {
            out,
            names: scenario.names.clone(),
            parents: scenario.edges.iter().map(|e| e.parent()).collect(),
        })
    }

    /// Writes one frame's rows.
    pub fn write(&mut self, f: &Sample<'_>) -> io::Result<()> {
        let name = |i: usize| self.names.get(i).map_or("", String::as_str);
        for (i, (pose, u)) in f.truth.iter().zip(f.commands).enumerate() {
            let t = f.t;
            write!(self.out, "{t:?},{},", name(i))?;
            match i
                .checked_sub(1)
                .and_then(|e| f.edges.get(e).zip(self.parents.get(e)))
            {
                Some((edge, &parent)) => {
                    let (r, e) = (edge.relative, edge.error);
                    write!(
                        self.out,
                        "{},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},",
                        name(parent),
                        pose.x,
                        pose.y,
                        pose.theta,
                        r.distance,
                        r.alpha,
                        e.distance,
                        e.alpha,
                        e.theta_f
                    )?;
                }
                None => write!(
                    self.out,
                    ",{:?},{:?},{:?},,,,,,",
                    pose.x, pose.y, pose.theta
                )?,
            }
            writeln!(
                self.out,
                "{:?},{:?},{:?}",
                u.twist.vx, u.twist.vy, u.twist.omega
            )?;
        }
        Ok(())
    }

    /// Flushes the file.
    pub fn finish(mut self) -> io::Result<()> {
        self.out.flush()
    }
}
