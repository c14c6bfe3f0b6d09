//! Progress of the long commands (`cloth`, `cloth sweep`, `bench`, `distmap sweep`): a bar on
//! stderr while it is a terminal; otherwise (a pipe, a log, CI) a plain line every few seconds,
//! so a run that takes minutes does not look hung.

use std::io::IsTerminal;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Seconds between plain progress lines; `GPGPU_PROGRESS_SECS` changes it (tests use a short one).
pub const DEFAULT_INTERVAL_SECS: f64 = 5.0;

/// The environment variable that sets the interval of the plain progress lines, in seconds.
pub const INTERVAL_VAR: &str = "GPGPU_PROGRESS_SECS";

/// A progress bar of `len` steps named `what` ("runs", "frames"): drawn on stderr while it is a
/// terminal; otherwise hidden, and a thread prints its state as one plain line to stderr every
/// [`interval`] until the bar is finished or dropped. Standard output is left to the results.
pub fn bar(len: u64, what: &str) -> ProgressBar {
    if std::io::stderr().is_terminal() {
        let pb = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
        let template =
            format!("{{bar:40}} {{pos}}/{{len}} {what}, {{elapsed}} (eta {{eta}}) {{msg}}");
        if let Ok(style) = ProgressStyle::with_template(&template) {
            pb.set_style(style);
        }
        return pb;
    }
    let pb = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::hidden());
    let weak = pb.downgrade();
    let what = what.to_string();
    let every = interval();
    let started = Instant::now();
    std::thread::spawn(move || {
        let mut next = started + every;
        loop {
            // Short naps, so the thread ends soon after the bar does.
            std::thread::sleep(Duration::from_millis(50).min(every));
            let Some(pb) = weak.upgrade() else { return };
            if pb.is_finished() {
                return;
            }
            if Instant::now() >= next {
                eprintln!(
                    "{}",
                    line(
                        pb.position(),
                        pb.length(),
                        &what,
                        started.elapsed(),
                        &pb.message()
                    )
                );
                next += every;
            }
        }
    });
    pb
}

/// The interval between plain progress lines: [`INTERVAL_VAR`] if it holds a positive number
/// of seconds, else [`DEFAULT_INTERVAL_SECS`] (with a warning if it holds something else).
pub fn interval() -> Duration {
    let secs = match std::env::var(INTERVAL_VAR) {
        Ok(v) if !v.trim().is_empty() => match v.trim().parse::<f64>() {
            Ok(s) if s.is_finite() && s > 0.0 && s <= 86_400.0 => s,
            _ => {
                eprintln!(
                    "warning: {INTERVAL_VAR}={v:?} is not a number of seconds from 0 to 86400; \
                     progress lines come every {DEFAULT_INTERVAL_SECS} s"
                );
                DEFAULT_INTERVAL_SECS
            }
        },
        _ => DEFAULT_INTERVAL_SECS,
    };
    Duration::from_secs_f64(secs)
}

/// A duration in words a person reads at a glance: `42 s`, `3 min 05 s`, `1 h 02 min`.
fn human(d: Duration) -> String {
    let s = d.as_secs();
    if s < 60 {
        format!("{s} s")
    } else if s < 3600 {
        format!("{} min {:02} s", s / 60, s % 60)
    } else {
        format!("{} h {:02} min", s / 3600, (s % 3600) / 60)
    }
}

/// One plain progress line: done of total, the share, the time so far, the time left at the
/// pace so far, and what runs now.
pub fn line(done: u64, total: Option<u64>, what: &str, elapsed: Duration, now: &str) -> String {
    let mut s = format!("progress: {done}");
    match total {
        Some(t) if t > 0 => {
            s.push_str(&format!(
                "/{t} {what} ({:.0}%), {} elapsed",
                100.0 * done.min(t) as f64 / t as f64,
                human(elapsed)
            ));
            if done > 0 && done < t {
                let left = elapsed.mul_f64((t - done) as f64 / done as f64);
                s.push_str(&format!(", about {} left", human(left)));
            }
        }
        _ => s.push_str(&format!(" {what}, {} elapsed", human(elapsed))),
    }
    if !now.is_empty() {
        s.push_str("; ");
        s.push_str(now);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_says_done_total_elapsed_and_time_left() {
        let l = line(
            5,
            Some(20),
            "runs",
            Duration::from_secs(10),
            "hang jacobi 4x2",
        );
        assert_eq!(
            l,
            "progress: 5/20 runs (25%), 10 s elapsed, about 30 s left; hang jacobi 4x2"
        );
        let l = line(0, Some(3), "frames", Duration::from_secs(125), "");
        assert_eq!(l, "progress: 0/3 frames (0%), 2 min 05 s elapsed");
        assert_eq!(human(Duration::from_secs(3720)), "1 h 02 min");
    }
}
