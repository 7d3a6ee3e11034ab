//! The device's episode server: frames in, episodes run on the
//! [`Process`], samples and records out.

use crate::OperatingPoint;
use crate::envelope::{Envelope, Unadmitted};
use crate::frame::{FrameReader, MAX_FRAME, OLDEST_PROTOCOL_VERSION, decode_versioned, encode_as};
use crate::load_step::LoadStep;
use crate::message::{
    Adoption, CHUNK_SAMPLES, EpisodeDone, Hello, LoopSettings, Reason, Refusal, Request, Response,
    RunEpisode, SampleChunk,
};
use crate::process::Process;
use embedded_io::Write;
use pid_core::{GainTableView, PidConfig};
use supervisor_core::{RuleState, SupervisedPid, SupervisorConfig, SupervisorError};

/// The device's side of the link, fixed at build or boot time (but for
/// the loop in force, which a host may replace inside the envelope).
#[derive(Clone, Copy, Debug)]
pub struct ServerConfig<'a> {
    /// The loop's controller settings (`Δt`, limits).
    pub pid: &'a PidConfig,
    /// The loop's supervisor: its baseline runs between episodes.
    pub supervisor: &'a SupervisorConfig,
    /// The loop every table must be made for: the device's own at boot, a
    /// host's once adopted ([`Request::Adopt`], [`Request::AdoptAt`]; its
    /// operating point is the server's, zero for the device's own loop).
    pub settings: LoopSettings,
    /// The loops it adopts from a host besides its own; `None`: only its
    /// own. Between episodes its own baseline (`pid`, `supervisor`) holds
    /// the idle setpoint whichever loop is in force.
    pub envelope: Option<Envelope>,
    /// The firmware's build number, reported in the hello.
    pub build_id: u32,
    /// Boots so far, reported in the hello.
    pub boot_count: u32,
    /// The setpoint the baseline holds between episodes.
    pub idle_setpoint: f32,
    /// Whether samples are paced in real time ([`Hello::paced`]).
    pub paced: bool,
}

/// What one frame led to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Served {
    /// A hello was sent.
    Hello,
    /// Episode `id` was sent: run now, or from the cache.
    Episode {
        /// The episode.
        id: u32,
        /// Answered from the cache.
        cached: bool,
    },
    /// Experiment `id` was sent: run now, or from the cache.
    #[cfg(feature = "experiments")]
    Experiment {
        /// The experiment.
        id: u32,
        /// Answered from the cache.
        cached: bool,
    },
    /// A host's loop was asked to be adopted, and the answer sent.
    Adoption {
        /// Whether it is in force now.
        adopted: bool,
    },
    /// The frame or its request was refused, and said so.
    Refused(Refusal),
}

/// The longest one-entry table the server runs: version 2, a rule block and
/// one entry; with feature `controller-form`, version 3, a controller block
/// more.
const MAX_TABLE: usize = 72
    + pid_core::RULE_BLOCK_LEN
    + if cfg!(feature = "controller-form") {
        pid_core::CONTROLLER_BLOCK_LEN
    } else {
        0
    }
    + 16
    + 4;

/// A request as the cache keys it: all of it, byte for byte, so that a
/// reused id with other gains runs again. (A CRC of it would not do: a CRC
/// over a table that ends in its own CRC comes out the same for every valid
/// table.)
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct RequestKey {
    id: u32,
    setpoint: u32,
    flags: [bool; 2],
    table: heapless::Vec<u8, MAX_TABLE>,
    /// The load step's `from`, `size` and `weight` (their bits); not in an
    /// image without `load-step`, whose requests have none.
    #[cfg(feature = "load-step")]
    load: Option<[u32; 3]>,
}

impl RequestKey {
    /// `None` for a table too long to be a one-entry table (refused anyway).
    fn of(request: &RunEpisode<'_>, load: Option<LoadStep>) -> Option<Self> {
        #[cfg(not(feature = "load-step"))]
        let _ = load;
        Some(Self {
            id: request.id,
            setpoint: request.setpoint.to_bits(),
            flags: [request.supervised, request.bumpless_switch],
            table: heapless::Vec::from_slice(request.table).ok()?,
            #[cfg(feature = "load-step")]
            load: load.map(|l| [l.from, l.size.to_bits(), l.weight.to_bits()]),
        })
    }
}

/// What the buffers hold: the request that filled them.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Held {
    /// An episode's (its end is [`Cache::done`]).
    Episode(RequestKey),
    /// A relay's, and its end: in the episode's slot, so that it costs no
    /// RAM of its own.
    #[cfg(feature = "experiments")]
    Relay(
        u32,
        [u8; commission_core::RELAY_CONFIG_LEN],
        crate::ExperimentDone,
    ),
}

/// The last episode or relay, kept to answer a repeated request without
/// running the process again.
#[derive(Debug)]
struct Cache<const N: usize> {
    key: Option<Held>,
    y: [f32; N],
    u: [f32; N],
    done: Option<EpisodeDone>,
}

/// Serves episodes over a byte stream: feed it every received byte
/// ([`EpisodeServer::receive`]); between episodes call
/// [`EpisodeServer::idle_sample`] at the sample rate to keep the baseline
/// in control. `S` is the rule state its controllers keep (a
/// [`supervisor_core::PaperOnly`] image refuses tables of other rules), `N`
/// the longest episode it holds.
#[derive(Debug)]
pub struct EpisodeServer<'a, S: RuleState, const N: usize> {
    config: ServerConfig<'a>,
    reader: FrameReader<MAX_FRAME>,
    idle: SupervisedPid<'a, S>,
    cache: Cache<N>,
    /// The operating point of the loop in force: zero for the device's own
    /// (which runs in the units it reports), an adopted loop's `rest`.
    rest: OperatingPoint,
}

/// Why a server cannot be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ServerError {
    /// The loop's baseline does not run on this controller.
    Supervisor(SupervisorError),
    /// Its episodes are longer than the `N` samples the server holds.
    EpisodeTooLong,
}

impl<'a, S: RuleState, const N: usize> EpisodeServer<'a, S, N> {
    /// A server for `config`'s loop, the baseline in control.
    ///
    /// # Errors
    /// [`ServerError`].
    pub fn new(config: ServerConfig<'a>) -> Result<Self, ServerError> {
        if usize::try_from(config.settings.episode_len).map_or(true, |len| len > N) {
            return Err(ServerError::EpisodeTooLong);
        }
        let mut idle = SupervisedPid::with_rule_state(config.pid, config.supervisor)
            .map_err(ServerError::Supervisor)?;
        idle.set_supervision(false);
        Ok(Self {
            config,
            reader: FrameReader::default(),
            idle,
            cache: Cache {
                key: None,
                y: [0.0; N],
                u: [0.0; N],
                done: None,
            },
            rest: OperatingPoint::ZERO,
        })
    }

    /// The hello this device sends to a host of the newest version.
    pub fn hello(&self) -> Hello {
        hello::<N>(&self.config, crate::PROTOCOL_VERSION)
    }

    /// Sends the hello unasked: at boot, so that the host sees a reset. In
    /// the oldest version, which every host reads.
    ///
    /// # Errors
    /// The stream's.
    pub fn announce<W: Write>(&self, out: &mut W) -> Result<(), W::Error> {
        let hello = hello::<N>(&self.config, OLDEST_PROTOCOL_VERSION);
        send(out, OLDEST_PROTOCOL_VERSION, &Response::Hello(hello))
    }

    /// One sample of the baseline towards the idle setpoint.
    pub fn idle_sample<P: Process>(&mut self, process: &mut P) {
        let y = process.measure();
        let u = self
            .idle
            .update(self.config.idle_setpoint, y)
            .unwrap_or_else(|fault| fault.output);
        process.actuate(u);
    }

    /// Takes one received byte; at the end of a frame serves it: a hello,
    /// an episode (run on `process`, or resent from the cache) or a
    /// refusal with its reason, written to `out`.
    ///
    /// # Errors
    /// The stream's.
    pub fn receive<P: Process, W: Write>(
        &mut self,
        byte: u8,
        process: &mut P,
        out: &mut W,
    ) -> Result<Option<Served>, W::Error> {
        let Self {
            config,
            reader,
            idle,
            cache,
            rest,
        } = self;
        let Some(frame) = reader.push(byte) else {
            return Ok(None);
        };
        // Answered in the version asked in; what cannot be read, in the
        // oldest, which every host reads.
        let (version, request) = match frame.and_then(decode_versioned::<Request<'_>>) {
            Ok(request) => request,
            Err(reason) => return refuse(out, OLDEST_PROTOCOL_VERSION, None, reason),
        };
        let run = match request {
            Request::Hello => {
                send(out, version, &Response::Hello(hello::<N>(config, version)))?;
                return Ok(Some(Served::Hello));
            }
            Request::RunEpisode(run) => (run, None),
            #[cfg(feature = "load-step")]
            Request::RunLoadEpisode(run) if version < 5 => {
                return refuse(out, version, Some(run.episode.id), Reason::Version);
            }
            #[cfg(feature = "load-step")]
            Request::RunLoadEpisode(run) => (run.episode, Some(run.load)),
            #[cfg(not(feature = "load-step"))]
            Request::RunLoadEpisode(never) => match never {},
            Request::Adopt(_) | Request::AdoptAt(_) => {
                let (table, at, oldest) = match request {
                    Request::AdoptAt(adopt) => (adopt.table, adopt.rest, 4),
                    Request::Adopt(adopt) => (adopt.table, OperatingPoint::ZERO, 3),
                    _ => return Ok(None),
                };
                if version < oldest {
                    return refuse(out, version, None, Reason::Version);
                }
                let before = (config.settings, *rest);
                return match adopt_loop::<N>(config, rest, table, at) {
                    Ok(adoption) => {
                        // A cached episode ran on another loop or from
                        // another rest: not an answer any more. (The same
                        // loop adopted again, as a host does at every
                        // connection, keeps it.)
                        if !(config.settings.same_as(&before.0) && *rest == before.1) {
                            cache.key = None;
                        }
                        send(out, version, &Response::Adoption(adoption))?;
                        Ok(Some(Served::Adoption {
                            adopted: adoption.adopted,
                        }))
                    }
                    Err(reason) => refuse(out, version, None, reason),
                };
            }
            Request::RetiredBump(never) => match never {},
            #[cfg(not(feature = "experiments"))]
            Request::RunRelay(never) => match never {},
            #[cfg(feature = "experiments")]
            Request::RunRelay(asked) => {
                let served = crate::experiment_run::serve(
                    config.pid,
                    version,
                    asked.id,
                    asked.relay,
                    process,
                    &mut cache.y,
                    &mut cache.u,
                    &mut cache.key,
                    out,
                )?;
                if served
                    == (Served::Experiment {
                        id: asked.id,
                        cached: false,
                    })
                {
                    resume_baseline(idle, config);
                }
                return Ok(Some(served));
            }
        };
        let (run, load) = run;
        let key = RequestKey::of(&run, load).map(Held::Episode);
        let cached = key.is_some() && cache.key == key;
        if !cached {
            if let Err(reason) = run_episode::<S, P, N>(config, *rest, &run, load, process, cache) {
                return refuse(out, version, Some(run.id), reason);
            }
            cache.key = key;
            resume_baseline(idle, config);
        }
        send_episode(out, version, cache, cached)?;
        Ok(Some(Served::Episode { id: run.id, cached }))
    }
}

/// The baseline takes over from where an episode or a relay left the
/// process.
// Kept out of line where the relay calls it too: 36 B less than inlined at
// both calls (one call alone is 24 B smaller inlined).
#[cfg_attr(feature = "experiments", inline(never))]
fn resume_baseline<S: RuleState>(idle: &mut SupervisedPid<'_, S>, config: &ServerConfig<'_>) {
    let _ = idle.start_episode(config.supervisor.baseline());
}

/// The hello of an exchange in `version`: a host checks that it speaks it.
fn hello<const N: usize>(config: &ServerConfig<'_>, version: u8) -> Hello {
    Hello {
        protocol: version,
        build_id: config.build_id,
        boot_count: config.boot_count,
        max_samples: u32::try_from(N).unwrap_or(u32::MAX),
        paced: config.paced,
        settings: config.settings,
    }
}

/// The controller and supervisor configuration of a table of the loop in
/// force at `rest`: the device's own law (`Δt`, filter, setpoint weight,
/// fault output) within the loop's output limits, in deviations (the
/// device's fault output, in its own units, moved by `rest`).
fn controller_of(
    config: &ServerConfig<'_>,
    rest: OperatingPoint,
    table: &GainTableView<'_>,
) -> Result<(PidConfig, SupervisorConfig), Reason> {
    // The law's form too: a table trained with a filter or a setpoint
    // weight is not run by a controller without them (nor the reverse).
    // (With feature `controller-form`; without it the reader refuses
    // version 3, and versions 1 and 2 state no form.)
    let form = table.controller();
    if cfg!(feature = "controller-form")
        && (form.derivative_filter != config.pid.derivative_filter()
            || form.setpoint_weight != config.pid.setpoint_weight())
    {
        return Err(Reason::Settings);
    }
    let pid = pid_at(config.pid, rest, table).map_err(|_| Reason::Settings)?;
    let supervisor = SupervisorConfig::from_table(table).map_err(|_| Reason::Table)?;
    Ok((pid, supervisor))
}

/// The device's law for a table's loop at `rest`: its output limits, and
/// the device's fault output (in its own units) as a deviation from rest.
fn pid_at(
    pid: &PidConfig,
    rest: OperatingPoint,
    table: &GainTableView<'_>,
) -> Result<PidConfig, pid_core::ConfigError> {
    let fault = pid.fault_output().map(|f| rest.deviation_of_output(f));
    pid.with_fault_output(None)?
        .with_limits(table.limits())?
        .with_fault_output(fault)
}

/// Adopts the loop of `table` at the operating point `at` when it is the
/// device's own or lies inside its envelope, and its law is this device's;
/// the answer says whether it is in force (and `rest` is then `at`).
fn adopt_loop<const N: usize>(
    config: &mut ServerConfig<'_>,
    rest: &mut OperatingPoint,
    table: &[u8],
    at: OperatingPoint,
) -> Result<Adoption, Reason> {
    let view = GainTableView::new(table).map_err(|_| Reason::Table)?;
    let settings = LoopSettings::of_table(&view);
    let outside = match config.envelope {
        _ if settings.same_as(&config.settings) && at.is_zero() => None,
        None => Some(None),
        Some(envelope) => match envelope.admits(&settings, at, N) {
            Err(bound) => Some(Some(bound)),
            // The device's safe output must be one the loop may give.
            Ok(()) if pid_at(config.pid, at, &view).is_err() => Some(Some(Unadmitted::FaultOutput)),
            Ok(()) => None,
        },
    };
    if outside.is_none() {
        // Its law and supervisor, as an episode's are checked (a rule this
        // image does not run is refused at the first episode, as a flashed
        // table's is).
        controller_of(config, at, &view)?;
        config.settings = settings;
        *rest = at;
    }
    Ok(Adoption {
        adopted: outside.is_none(),
        outside: outside.flatten(),
        envelope: config.envelope,
    })
}

/// Checks `run` (and its load step) against the loop and runs it into
/// `cache`; a refused request leaves the cache as it was. (`load` is
/// `None` in an image without the feature `load-step`, which reads no
/// request that has one.)
fn run_episode<S: RuleState, P: Process, const N: usize>(
    config: &ServerConfig<'_>,
    rest: OperatingPoint,
    run: &RunEpisode<'_>,
    load: Option<LoadStep>,
    process: &mut P,
    cache: &mut Cache<N>,
) -> Result<(), Reason> {
    let table = GainTableView::new(run.table).map_err(|_| Reason::Table)?;
    if !LoopSettings::of_table(&table).same_as(&config.settings) {
        return Err(Reason::Settings);
    }
    let mut entries = table.entries();
    let (Some(entry), None) = (entries.next(), entries.next()) else {
        return Err(Reason::NotOneEntry);
    };
    if !run.setpoint.is_finite()
        || config
            .envelope
            .is_some_and(|envelope| !envelope.holds_setpoint(run.setpoint + rest.y))
    {
        return Err(Reason::Setpoint);
    }
    let (pid, supervisor) = controller_of(config, rest, &table)?;
    let supervisor = supervisor.with_bumpless_switch(run.bumpless_switch);
    let samples = config.settings.episode_len;
    // The step at the process input from `from` on, held within the
    // actuator's range, and its errors weighed as the simulator weighs
    // them (`sim::Simulator` applies the weight only when it is not 1).
    #[cfg(feature = "load-step")]
    let (supervisor, load) = match load {
        None => (supervisor, None),
        Some(step) if !step.fits(samples) => return Err(Reason::Load),
        Some(step) => {
            let weighted = if step.weight == 1.0 {
                supervisor
            } else {
                supervisor
                    .with_cost_weight(step.from, step.weight)
                    .map_err(|_| Reason::Load)?
            };
            let [low, high] = config.envelope.map_or(
                [config.pid.limits().min(), config.pid.limits().max()],
                |e| e.limits,
            );
            (weighted, Some((step, low, high)))
        }
    };
    #[cfg(not(feature = "load-step"))]
    let _ = load;
    let mut controller =
        SupervisedPid::<S>::with_rule_state(&pid, &supervisor).map_err(|e| match e {
            SupervisorError::UnsupportedRule => Reason::Rule,
            _ => Reason::Table,
        })?;
    controller.set_supervision(run.supervised);
    // Gains that overflow the discrete law run as the baseline, as in the
    // simulator: the record says so (explored = baseline).
    let explored = match controller.start_episode(entry.gains) {
        Ok(()) => entry.gains,
        Err(_) => supervisor.baseline(),
    };
    // Checked: from here on the cache holds this episode, not the last.
    cache.key = None;
    process.start_episode();
    #[cfg(feature = "load-step")]
    let mut n = 0u32;
    for (y_n, u_n) in cache
        .y
        .iter_mut()
        .zip(cache.u.iter_mut())
        .take(samples as usize)
    {
        // In deviations from rest, as the host's loop runs.
        let y = rest.deviation(process.measure());
        let u = controller
            .update(run.setpoint, y)
            .unwrap_or_else(|fault| fault.output);
        (*y_n, *u_n) = (y, u);
        #[cfg(feature = "load-step")]
        let applied = match load {
            // The load enters in deviation, as the simulator's plant input
            // `u + d`, then at rest; only these samples can leave the
            // actuator's range (`u` is within the loop's limits).
            Some((step, low, high)) if n >= step.from => {
                rest.applied(u + step.size).max(low).min(high)
            }
            _ => rest.applied(u),
        };
        #[cfg(feature = "load-step")]
        {
            n = n.saturating_add(1);
        }
        #[cfg(not(feature = "load-step"))]
        let applied = rest.applied(u);
        process.actuate(applied);
    }
    cache.done = Some(EpisodeDone {
        id: run.id,
        cached: false,
        explored: [explored.kp(), explored.ti(), explored.td()],
        record: controller.record(),
    });
    Ok(())
}

/// The cached episode's samples, chunk by chunk, then its end.
fn send_episode<W: Write, const N: usize>(
    out: &mut W,
    version: u8,
    cache: &Cache<N>,
    cached: bool,
) -> Result<(), W::Error> {
    let Some(done) = cache.done else {
        return Ok(());
    };
    send_samples(
        out,
        version,
        done.id,
        &cache.y,
        &cache.u,
        done.record.samples,
    )?;
    send(
        out,
        version,
        &Response::Done(EpisodeDone { cached, ..done }),
    )
}

/// The first `samples` of `y` and `u`, chunk by chunk, as `id`'s.
pub(crate) fn send_samples<W: Write>(
    out: &mut W,
    version: u8,
    id: u32,
    y: &[f32],
    u: &[f32],
    samples: u32,
) -> Result<(), W::Error> {
    let len = (samples as usize).min(y.len()).min(u.len());
    let chunks = y
        .get(..len)
        .unwrap_or_default()
        .chunks(CHUNK_SAMPLES)
        .zip(u.get(..len).unwrap_or_default().chunks(CHUNK_SAMPLES));
    let mut first = 0u32;
    for (y, u) in chunks {
        let (Ok(y), Ok(u)) = (heapless::Vec::from_slice(y), heapless::Vec::from_slice(u)) else {
            continue;
        };
        let count = y.len() as u32;
        send(
            out,
            version,
            &Response::Samples(SampleChunk { id, first, y, u }),
        )?;
        first = first.saturating_add(count);
    }
    Ok(())
}

pub(crate) fn refuse<W: Write>(
    out: &mut W,
    version: u8,
    id: Option<u32>,
    reason: Reason,
) -> Result<Option<Served>, W::Error> {
    let refusal = Refusal { id, reason };
    send(out, version, &Response::Refused(refusal))?;
    Ok(Some(Served::Refused(refusal)))
}

/// Writes one frame. Every response fits in [`MAX_FRAME`] by construction
/// (`tests/server.rs` sends the largest of each kind), so an encoding
/// failure cannot happen and sends nothing.
pub(crate) fn send<W: Write>(out: &mut W, version: u8, message: &Response) -> Result<(), W::Error> {
    let mut wire = [0u8; MAX_FRAME + 1];
    match encode_as(version, message, &mut wire) {
        Ok(len) => out.write_all(wire.get(..len).unwrap_or_default()),
        Err(_) => Ok(()),
    }
}

impl core::fmt::Display for ServerError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Supervisor(e) => write!(f, "the loop's supervisor: {e}"),
            Self::EpisodeTooLong => {
                f.write_str("the loop's episodes are longer than the server holds")
            }
        }
    }
}

impl core::error::Error for ServerError {}
