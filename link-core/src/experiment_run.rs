//! The device running a relay on its process: the episode buffers lend it
//! their memory, and their cache slot keeps its request, so it adds no RAM
//! of its own but the relay's state on the stack.

use crate::experiment::{ExperimentDone, ExperimentOutcome};
use crate::message::{Reason, Response};
use crate::process::Process;
use crate::server::{Held, Served, refuse, send, send_samples};
use commission_core::{Progress, RELAY_CONFIG_LEN, Relay, RelayConfig};
use embedded_io::Write;
use pid_core::PidConfig;

/// Runs relay `id`, `asked` (`None`: bytes that are not a relay), on
/// `process` into `y` and `u` from its start condition (or resends their
/// record when `held` says they hold this request's), and answers with the
/// record and its end. `held` then says the buffers hold the relay, as
/// soon as it has run (before anything is sent, so that a failed send
/// leaves no stale episode key over its record).
// The server's parts, borrowed apart: a struct of them would be built for
// this one call.
#[allow(clippy::too_many_arguments)]
// Kept out of line: inlined into `receive` the image is 252 B larger.
#[inline(never)]
pub(crate) fn serve<P: Process, W: Write>(
    pid: &PidConfig,
    version: u8,
    id: u32,
    asked: &[u8],
    process: &mut P,
    y: &mut [f32],
    u: &mut [f32],
    held: &mut Option<Held>,
    out: &mut W,
) -> Result<Served, W::Error> {
    let refused = |reason| {
        Served::Refused(crate::Refusal {
            id: Some(id),
            reason,
        })
    };
    if version < 6 {
        refuse(out, version, Some(id), Reason::Version)?;
        return Ok(refused(Reason::Version));
    }
    // Compared as the bytes asked for: a configuration that does not run is
    // never held.
    let cached = match &*held {
        Some(Held::Relay(held_id, bytes, done)) if *held_id == id && bytes[..] == *asked => {
            Some(*done)
        }
        _ => None,
    };
    let done = match cached {
        Some(done) => ExperimentDone {
            cached: true,
            ..done
        },
        None => {
            let config = RelayConfig::from_bytes(asked);
            let relay = config
                .as_ref()
                .and_then(|c| Relay::new(c, pid.limits(), y, u).ok());
            let (Some(mut relay), Ok(bytes)) = (relay, <[u8; RELAY_CONFIG_LEN]>::try_from(asked))
            else {
                refuse(out, version, Some(id), Reason::Experiment)?;
                return Ok(refused(Reason::Experiment));
            };
            process.start_episode();
            let (outcome, samples) = loop {
                let sample = relay.update(process.measure());
                process.actuate(sample.output);
                match sample.progress {
                    Progress::Running => {}
                    Progress::Done(recorded) => break (ExperimentOutcome::Ran, recorded),
                    Progress::Aborted(why) => {
                        let recorded = u32::try_from(relay.recorded()).unwrap_or(u32::MAX);
                        break (ExperimentOutcome::Aborted(why.code()), recorded);
                    }
                }
            };
            let done = ExperimentDone {
                id,
                cached: false,
                ran: relay.ran(),
                samples,
                outcome,
            };
            // The buffers hold the relay's record now.
            *held = Some(Held::Relay(id, bytes, done));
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
