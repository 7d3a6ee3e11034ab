//! The device running a commissioning experiment on its process: the
//! episode buffers lend it their memory, so it adds no RAM of its own but
//! the experiment's state on the stack.

use crate::experiment::{ExperimentDone, ExperimentOutcome, RunBump, RunRelay};
use crate::message::{Reason, Request, Response};
use crate::process::Process;
use crate::server::RequestKey;
use crate::server::{Served, refuse, send, send_samples};
use commission_core::{Abort, Bump, Progress, Relay, Sample};
use embedded_io::Write;
use pid_core::PidConfig;

/// An experiment request, as the cache keeps it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum ExperimentRequest {
    Relay(RunRelay),
    Bump(RunBump),
}

impl ExperimentRequest {
    pub(crate) fn of(request: &Request<'_>) -> Option<Self> {
        match request {
            Request::RunRelay(r) => Some(Self::Relay(*r)),
            Request::RunBump(b) => Some(Self::Bump(*b)),
            _ => None,
        }
    }

    fn id(&self) -> u32 {
        match self {
            Self::Relay(r) => r.id,
            Self::Bump(b) => b.id,
        }
    }
}

/// Runs `asked` on `process` into `y` and `u` (or resends the cached
/// one), and answers with the record and its end.
#[allow(clippy::too_many_arguments)]
pub(crate) fn serve<P: Process, W: Write>(
    pid: &PidConfig,
    version: u8,
    asked: ExperimentRequest,
    process: &mut P,
    y: &mut [f32],
    u: &mut [f32],
    cache: &mut Option<(ExperimentRequest, ExperimentDone)>,
    episode_key: &mut Option<RequestKey>,
    out: &mut W,
) -> Result<Served, W::Error> {
    let id = asked.id();
    if version < 2 {
        return refuse(out, version, Some(id), Reason::Version)
            .map(|_| refused(id, Reason::Version));
    }
    let done = match cache {
        Some((request, done)) if *request == asked => ExperimentDone {
            cached: true,
            ..*done
        },
        _ => {
            let Some(done) = run(pid, asked, process, y, u) else {
                return refuse(out, version, Some(id), Reason::Experiment)
                    .map(|_| refused(id, Reason::Experiment));
            };
            // The buffers hold the experiment now, not the last episode.
            *episode_key = None;
            *cache = Some((asked, done));
            done
        }
    };
    send_samples(out, version, id, y, u, done.samples)?;
    send(out, version, &Response::ExperimentDone(done))?;
    Ok(Served::Experiment {
        id,
        cached: done.cached,
    })
}

fn refused(id: u32, reason: Reason) -> Served {
    Served::Refused(crate::Refusal {
        id: Some(id),
        reason,
    })
}

/// Runs the experiment; `None` for a configuration the device refuses.
fn run<P: Process>(
    pid: &PidConfig,
    asked: ExperimentRequest,
    process: &mut P,
    y: &mut [f32],
    u: &mut [f32],
) -> Option<ExperimentDone> {
    let limits = pid.limits();
    let (outcome, ran, written) = match asked {
        ExperimentRequest::Relay(r) => {
            let config = r.config(limits).ok()?;
            let mut relay = Relay::new(&config, y, u);
            let (end, ran) = drive(process, |y| relay.update(y));
            let outcome = end.map_or_else(ExperimentOutcome::aborted, |result| {
                ExperimentOutcome::Relay(result.into())
            });
            (outcome, ran, relay.record().written())
        }
        ExperimentRequest::Bump(b) => {
            let config = b.config(limits).ok()?;
            let mut bump = Bump::new(&config, y, u).ok()?;
            let (end, ran) = drive(process, |y| bump.update(y));
            let outcome = end.map_or_else(ExperimentOutcome::aborted, |_| ExperimentOutcome::Bump);
            (outcome, ran, bump.record().written())
        }
    };
    let held = in_order(y, u, written);
    Some(ExperimentDone {
        id: asked.id(),
        cached: false,
        ran,
        samples: u32::try_from(held).unwrap_or(u32::MAX),
        outcome,
    })
}

/// Runs an experiment's `update` on `process`, one sample at a time, until
/// it ends: how (its result, or why it stopped) and after how many samples.
fn drive<P: Process, R>(
    process: &mut P,
    mut update: impl FnMut(f32) -> Sample<R>,
) -> (Result<R, Abort>, u32) {
    let mut ran = 0u32;
    loop {
        let sample = update(process.measure());
        process.actuate(sample.output);
        ran = ran.saturating_add(1);
        match sample.progress {
            Progress::Running => {}
            Progress::Done(result) => return (Ok(result), ran),
            Progress::Aborted(why) => return (Err(why), ran),
        }
    }
}

/// Puts the record's samples first, oldest first, as [`Ring`] wrote
/// `written` of them into `y` and `u`; returns how many it holds.
fn in_order(y: &mut [f32], u: &mut [f32], written: usize) -> usize {
    let capacity = y.len().min(u.len());
    if written > capacity {
        let oldest = written.checked_rem(capacity).unwrap_or(0);
        for buffer in [y, u] {
            // Rotated by three reversals: `rotate_left` brings a generic
            // rotation and `memmove` into the image (1.8 KB of the
            // Cortex-M4 episode server's flash), `reverse` a swap loop.
            if let Some((older, newer)) = buffer
                .get_mut(..capacity)
                .and_then(|b| b.split_at_mut_checked(oldest))
            {
                older.reverse();
                newer.reverse();
            }
            if let Some(held) = buffer.get_mut(..capacity) {
                held.reverse();
            }
        }
        capacity
    } else {
        written
    }
}
