//! Episodes on a device over a link (docs/WIRE.md): each request is sent
//! until its whole answer has arrived, so that lost, corrupted, duplicated
//! or late bytes and a reset board cost time, never an episode.

use crate::EpisodeRunner;
use crate::error::{Error, Result};
use crate::link::Transport;
use commission_core::RelayConfig;
use link_core::{
    Adopt, AdoptAt, Adoption, EpisodeDone, ExperimentDone, FrameReader, Hello, LoadStep,
    LoopSettings, MAX_FRAME, OLDEST_PROTOCOL_VERSION, OperatingPoint, PROTOCOL_VERSION, Reason,
    Request, Response, RunEpisode, RunLoadEpisode, RunRelay, Unadmitted, decode, encode_as,
};
use loop_file::LoopDefinition;
use loop_file::table::{self, LoopTable};
use pid_core::{GainTableView, Gains};
use serde::{Deserialize, Serialize};
use sim::Episode;
use std::collections::VecDeque;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

/// How long to wait for an answer and how often to ask.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkTiming {
    /// Silence after which a request is sent again (beyond the episode's
    /// own duration on a paced device).
    pub timeout: Duration,
    /// Sends of one request before the run stops.
    pub attempts: u32,
}

impl LinkTiming {
    /// The timing `--link-timeout SECONDS` and `--link-attempts N` give.
    ///
    /// # Errors
    /// [`Error::Invalid`] for no attempt, or a timeout not in (0 s, a day).
    pub fn from_flags(timeout_s: f64, attempts: u32) -> Result<Self> {
        if attempts == 0 {
            return Err(Error::invalid("--link-attempts must be at least 1"));
        }
        let timeout = Duration::try_from_secs_f64(timeout_s)
            .ok()
            .filter(|t| !t.is_zero() && t.as_secs() < 86_400)
            .ok_or_else(|| {
                Error::invalid(format!(
                    "--link-timeout {}: seconds, more than 0 and less than a day",
                    loop_file::shown(timeout_s)
                ))
            })?;
        Ok(Self { timeout, attempts })
    }
}

impl Default for LinkTiming {
    fn default() -> Self {
        Self {
            timeout: Duration::from_secs(2),
            attempts: 20,
        }
    }
}

/// What the link did: `link.json`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LinkStats {
    /// The device's hello when the run connected.
    pub first_hello: Option<HelloJson>,
    /// Its last hello.
    pub last_hello: Option<HelloJson>,
    /// Episodes completed over the link.
    pub episodes: u64,
    /// Requests sent, repeats included.
    pub requests: u64,
    /// Requests sent again (timeout, refused frame, reset, missing samples).
    pub repeats: u64,
    /// Frames received that failed their checks.
    pub bad_frames: u64,
    /// Episodes the device answered from its cache.
    pub cached: u64,
    /// Resets of the device seen (a hello with a new boot count), over
    /// every part of a resumed run.
    pub resets: u64,
    /// Times the link was lost and opened again within a part.
    pub reconnects: u64,
    /// Times the device adopted the run's loop (protocol 3): once per boot
    /// of a device whose own loop is another (absent from a `link.json` of
    /// an older pidtune: 0).
    #[serde(default)]
    pub adoptions: u64,
    /// Parts of the run: 1, and one more for each `--resume` on the link.
    pub parts: u64,
    /// Why each earlier part stopped.
    pub earlier_stops: Vec<String>,
    /// Wall time in the link's episodes (s).
    pub wall_s: f64,
}

impl LinkStats {
    /// The stats of a run whose earlier parts did `self` and whose latest
    /// part did `later` (which stopped with `self_stop`, if it did): the
    /// counts add up, the first hello is the first part's, and a later
    /// part that starts on another boot of the device counts a reset.
    pub fn then(&self, later: &Self, self_stop: Option<String>) -> Self {
        let rebooted = match (&self.last_hello, &later.first_hello) {
            (Some(before), Some(after)) => u64::from(before.boot_count != after.boot_count),
            _ => 0,
        };
        let mut earlier_stops = self.earlier_stops.clone();
        earlier_stops.extend(self_stop);
        Self {
            first_hello: self
                .first_hello
                .clone()
                .or_else(|| later.first_hello.clone()),
            last_hello: later.last_hello.clone().or_else(|| self.last_hello.clone()),
            episodes: self.episodes + later.episodes,
            requests: self.requests + later.requests,
            repeats: self.repeats + later.repeats,
            bad_frames: self.bad_frames + later.bad_frames,
            cached: self.cached + later.cached,
            resets: self.resets + later.resets + rebooted,
            reconnects: self.reconnects + later.reconnects,
            adoptions: self.adoptions + later.adoptions,
            parts: self.parts + later.parts,
            earlier_stops,
            wall_s: self.wall_s + later.wall_s,
        }
    }
}

/// A hello, as `link.json` reports it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HelloJson {
    /// Protocol version.
    pub protocol: u8,
    /// Firmware build, hexadecimal.
    pub build_id: String,
    /// Boots so far.
    pub boot_count: u32,
    /// Longest episode.
    pub max_samples: u32,
    /// Samples paced in real time.
    pub paced: bool,
}

impl From<&Hello> for HelloJson {
    fn from(h: &Hello) -> Self {
        Self {
            protocol: h.protocol,
            build_id: format!("{:08x}", h.build_id),
            boot_count: h.boot_count,
            max_samples: h.max_samples,
            paced: h.paced,
        }
    }
}

/// Opens the link again after it was lost (a TCP reconnect, the serial
/// port reopened, the emulator restarted).
pub type Reopen = Box<dyn FnMut() -> Result<Box<dyn Transport>> + Send>;

/// The loop's episodes on a device.
pub struct DeviceRunner {
    transport: Box<dyn Transport>,
    reopen: Option<Reopen>,
    frames: FrameStream,
    /// The run's loop; `None` on a commissioning link, which runs the
    /// device's own loop's experiments and no episode.
    tables: Option<LoopTable>,
    /// The baseline's one-entry table: the loop a device adopts.
    baseline_table: Vec<u8>,
    /// `[loop] rest`: the operating point a device that reports absolute
    /// measurements converts them at (protocol 4); zero for deviations.
    rest: OperatingPoint,
    settings: LoopSettings,
    setpoint: f32,
    supervised: bool,
    bumpless_switch: bool,
    /// `[objective] load`'s step after the setpoint step, and the weight of
    /// the errors after it (protocol 5); `None`: the setpoint step alone.
    load: Option<LoadStep>,
    sample_time: f64,
    samples: usize,
    next_id: u32,
    timing: LinkTiming,
    hello: Hello,
    /// The protocol version of this link: the newest both sides speak.
    version: u8,
    stats: Arc<Mutex<LinkStats>>,
}

impl std::fmt::Debug for DeviceRunner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DeviceRunner")
            .field("hello", &self.hello)
            .field("next_id", &self.next_id)
            .finish_non_exhaustive()
    }
}

/// The tables of `definition`'s loop as its simulator states them: the
/// benchmark and the rule in force.
fn loop_table(definition: &LoopDefinition) -> Result<LoopTable> {
    let model = definition.noise_free().simulator()?;
    Ok(LoopTable::new(
        definition,
        model.benchmark_mse(),
        model.rule().settings(),
    ))
}

/// One table's bytes.
fn table_bytes(tables: &LoopTable, gains: Gains) -> Result<Vec<u8>> {
    Ok(table::encode(&tables.with_gains(gains)?)?)
}

impl DeviceRunner {
    /// Connects over `transport`, asks for the device's hello and checks
    /// that it runs `definition`'s loop. `first_id` numbers the first
    /// episode (a resumed run continues its numbering, so that a request
    /// repeated across the interruption is answered from the device's
    /// cache).
    ///
    /// # Errors
    /// [`Error::Invalid`] for a loop a device cannot run as the simulator
    /// does; [`Error::Link`] for no answer, another protocol or another loop.
    pub fn connect(
        transport: Box<dyn Transport>,
        definition: &LoopDefinition,
        first_id: u32,
        timing: LinkTiming,
    ) -> Result<Self> {
        refuse_simulator_only(definition)?;
        let tables = loop_table(definition)?;
        let baseline_table = table_bytes(&tables, definition.setup.baseline)?;
        let settings = LoopSettings::of_table(&GainTableView::new(&baseline_table)?);
        let mut device = Self {
            tables: Some(tables),
            baseline_table,
            rest: OperatingPoint {
                u: definition.rest[0] as f32,
                y: definition.rest[1] as f32,
            },
            setpoint: definition.setup.test.setpoint,
            supervised: definition.setup.supervised,
            bumpless_switch: definition.setup.bumpless_switch,
            load: definition
                .objective
                .and(definition.setup.disturbance)
                .map(|d| LoadStep {
                    from: d.start,
                    size: d.magnitude,
                    weight: d.weight,
                }),
            sample_time: definition.setup.sample_time,
            samples: definition.setup.test.samples as usize,
            next_id: first_id,
            ..Self::unconnected(transport, timing, settings)
        };
        device.handshake()?;
        Ok(device)
    }

    /// A runner over `transport` for `settings`, before its hello: no loop
    /// to run episodes of (a commissioning link's state), numbering from 0.
    fn unconnected(
        transport: Box<dyn Transport>,
        timing: LinkTiming,
        settings: LoopSettings,
    ) -> Self {
        Self {
            transport,
            reopen: None,
            frames: FrameStream::default(),
            tables: None,
            baseline_table: Vec::new(),
            rest: OperatingPoint::ZERO,
            settings,
            setpoint: 0.0,
            supervised: false,
            bumpless_switch: false,
            load: None,
            sample_time: 0.0,
            samples: 0,
            next_id: 0,
            timing,
            hello: Hello {
                protocol: PROTOCOL_VERSION,
                build_id: 0,
                boot_count: 0,
                max_samples: 0,
                paced: false,
                settings,
            },
            version: PROTOCOL_VERSION,
            stats: Arc::new(Mutex::new(LinkStats {
                parts: 1,
                ..LinkStats::default()
            })),
        }
    }

    /// Connects to a device for its commissioning experiments, on the loop
    /// it controls now (its own, as its hello states it): the link of
    /// `pidtune commission`, before there is a loop file. It runs
    /// experiments ([`DeviceRunner::run_experiment`]), not episodes.
    ///
    /// # Errors
    /// [`Error::Link`] for no answer or another protocol.
    pub fn commissioning(transport: Box<dyn Transport>, timing: LinkTiming) -> Result<Self> {
        // The device's own loop replaces these at its hello.
        let settings = LoopSettings {
            sample_time: 0.0,
            limits: [0.0; 2],
            ranges: [0.0; 6],
            baseline: [0.0; 3],
            benchmark_mse: 0.0,
            lambda: 0.0,
            episode_len: 0,
        };
        let mut device = Self::unconnected(transport, timing, settings);
        device.handshake()?;
        Ok(device)
    }

    /// The device's hello: the loop in force, its buffer, its pacing.
    pub fn hello(&self) -> &Hello {
        &self.hello
    }

    /// The run's loop; an error on a commissioning link.
    fn tables(&self) -> Result<&LoopTable> {
        self.tables.as_ref().ok_or_else(|| {
            Error::Link("a commissioning link runs experiments, not episodes".into())
        })
    }

    /// Opens the link again with `reopen` when it is lost, up to the
    /// timing's attempts, a timeout apart, before the run stops: the device
    /// says hello again (a rebooted one with its new boot count, counted as
    /// a reset) and the request in flight is sent again (a device that kept
    /// its cache answers it from there).
    #[must_use]
    pub fn reconnecting(mut self, reopen: Reopen) -> Self {
        self.reopen = Some(reopen);
        self
    }

    /// What the link did: a handle that stays valid after the runner has
    /// been moved into a session.
    pub fn stats(&self) -> Arc<Mutex<LinkStats>> {
        Arc::clone(&self.stats)
    }

    fn count(&self, update: impl FnOnce(&mut LinkStats)) {
        update(&mut self.stats.lock().unwrap_or_else(PoisonError::into_inner));
    }

    /// Says hello in the newest version, and again one version older each
    /// time the device refuses the version (an older firmware).
    fn handshake(&mut self) -> Result<()> {
        self.version = PROTOCOL_VERSION;
        let mut attempts = 0;
        // A hello in an older version than asked is not the answer to this
        // one: a board's announcement at boot, which every board makes in
        // the oldest version whatever it speaks. It is taken (in its
        // version) only when no answer in the asked one comes.
        let mut announced = None;
        // A refused version is an answer, not a lost attempt.
        'attempts: while attempts < self.timing.attempts {
            attempts += 1;
            let request = frame(self.version, &Request::Hello)?;
            self.send(&request)?;
            let deadline = deadline_after(self.timing.timeout);
            while let Some(received) = self.frames.next(&mut *self.transport, deadline)? {
                if let Ok(Response::Refused(refusal)) = received
                    && refusal.reason == Reason::Version
                    && self.version > OLDEST_PROTOCOL_VERSION
                {
                    self.version -= 1;
                    attempts -= 1;
                    continue 'attempts;
                }
                if let Ok(Response::Hello(hello)) = received {
                    if hello.protocol < self.version {
                        announced = Some(hello);
                        continue;
                    }
                    return self.take_hello(&hello);
                }
            }
            if let Some(hello) = announced.take() {
                self.version = hello.protocol;
                return self.take_hello(&hello);
            }
        }
        Err(Error::Link(format!(
            "the device did not answer a hello in {} attempts of {:?}",
            self.timing.attempts, self.timing.timeout
        )))
    }

    /// The handshake's hello: checked, the run's loop adopted or its table
    /// checked, and counted.
    fn take_hello(&mut self, hello: &Hello) -> Result<()> {
        // A device of protocol 3 checks the run's table, its controller's
        // form included, before the first episode: by adopting the loop it
        // already has, when it has it.
        if !self.accept_hello(hello)? && self.version >= 3 && self.tables.is_some() {
            self.adopt(hello)?;
        }
        self.count(|s| {
            s.first_hello.get_or_insert_with(|| HelloJson::from(hello));
        });
        Ok(())
    }

    /// Checks a hello against the run, has the device adopt the run's loop
    /// when it states another (and says so: `true`); counts a reset.
    fn accept_hello(&mut self, hello: &Hello) -> Result<bool> {
        if !(OLDEST_PROTOCOL_VERSION..=PROTOCOL_VERSION).contains(&hello.protocol) {
            return Err(Error::Link(format!(
                "the device speaks protocol version {}, this pidtune \
                 {OLDEST_PROTOCOL_VERSION}..={PROTOCOL_VERSION}: flash a matching firmware",
                hello.protocol
            )));
        }
        let mut hello = *hello;
        // The link's version is the one the handshake agreed on; a hello
        // may be in an older one (a board's announcement after a reset).
        if !self.rest.is_zero() && self.version < 4 {
            return Err(Error::Link(format!(
                "the run's loop is at the operating point u = {}, y = {} (loop.rest), which a \
                 device of protocol {} cannot take: flash a firmware of protocol 4, or give a loop \
                 whose signals are the device's own (rest [0, 0])",
                self.rest.u, self.rest.y, self.version
            )));
        }
        if self.load.is_some() && self.version < 5 {
            return Err(Error::Link(format!(
                "the run's loop puts a load step in each episode ([objective] load), which a \
                 device of protocol {} does not apply: flash a firmware of protocol 5 built with \
                 link-core's `load-step` feature",
                self.version
            )));
        }
        if (hello.max_samples as usize) < self.samples {
            return Err(Error::Link(format!(
                "the device holds episodes of {} samples, the run's have {}",
                hello.max_samples, self.samples
            )));
        }
        // A commissioning link takes the device's own loop.
        if self.tables.is_none() {
            self.settings = hello.settings;
            self.sample_time = f64::from(hello.settings.sample_time);
        }
        let adopted = !hello.settings.same_as(&self.settings) || !self.rest.is_zero();
        if adopted {
            if self.version < 3 {
                return Err(Error::Link(format!(
                    "the device controls another loop than this run's config: {} (it speaks \
                     protocol {}; a device of protocol 3 with an envelope adopts the run's loop)",
                    settings_difference(&hello.settings, &self.settings),
                    self.version
                )));
            }
            hello.settings = self.adopt(&hello)?;
            self.count(|s| s.adoptions += 1);
        }
        self.hello = hello;
        self.count(|s| {
            if s.last_hello
                .as_ref()
                .is_some_and(|h| h.boot_count != hello.boot_count)
            {
                s.resets += 1;
            }
            s.last_hello = Some(HelloJson::from(&hello));
        });
        Ok(adopted)
    }

    /// Asks a device that said `hello` to adopt the run's loop (protocol
    /// 3, at its operating point from 4): another loop than its own, or its
    /// own to check the run's table; returns the settings then in force.
    fn adopt(&mut self, hello: &Hello) -> Result<LoopSettings> {
        let table = &self.baseline_table;
        let request = if self.version >= 4 {
            frame(
                self.version,
                &Request::AdoptAt(AdoptAt {
                    table,
                    rest: self.rest,
                }),
            )?
        } else {
            frame(self.version, &Request::Adopt(Adopt { table }))?
        };
        for _ in 0..self.timing.attempts {
            self.send(&request)?;
            let deadline = deadline_after(self.timing.timeout);
            while let Some(received) = self.frames.next(&mut *self.transport, deadline)? {
                match received {
                    Ok(Response::Adoption(adoption)) => {
                        return self.adopted(hello, &adoption);
                    }
                    Ok(Response::Refused(refusal)) if refusal.id.is_none() => {
                        let why = match refusal.reason {
                            // What the hello cannot say: the law's form.
                            Reason::Table | Reason::Settings => {
                                "its checks refuse the run's gain table: a table with \
                                 [controller] setpoint_weight or derivative_filter (version 3) \
                                 needs a device built with pid-core's `controller-form` and the \
                                 same law, and a device of that law refuses a table without it"
                            }
                            other => describe(other),
                        };
                        return Err(Error::Link(format!(
                            "the device refuses this run's loop before its first episode: {why}"
                        )));
                    }
                    _ => {}
                }
            }
        }
        Err(Error::Link(format!(
            "the device did not answer the run's loop in {} attempts of {:?}",
            self.timing.attempts, self.timing.timeout
        )))
    }

    /// The settings an adoption put in force, or why the run cannot use it.
    fn adopted(&self, hello: &Hello, adoption: &Adoption) -> Result<LoopSettings> {
        let Some(envelope) = adoption.envelope else {
            // A device without an envelope runs its own loop only.
            return if adoption.adopted {
                Ok(self.settings)
            } else {
                Err(Error::Link(format!(
                    "the device controls another loop than this run's config, and adopts none: {}",
                    settings_difference(&hello.settings, &self.settings)
                )))
            };
        };
        let bounds = format!(
            "Δt {} s, outputs within [{}, {}], setpoints within [{}, {}], T ≤ {} samples",
            envelope.sample_time,
            envelope.limits[0],
            envelope.limits[1],
            envelope.setpoints[0],
            envelope.setpoints[1],
            hello.max_samples
        );
        if let Some(outside) = adoption.outside {
            let what = match outside {
                Unadmitted::SampleTime => {
                    format!("the run's Δt is {} s", self.settings.sample_time)
                }
                Unadmitted::Limits => {
                    let [lo, hi] = self.rest.output_limits(self.settings.limits);
                    format!(
                        "the run's output limits [{}, {}]{} leave the device's range",
                        self.settings.limits[0],
                        self.settings.limits[1],
                        if self.rest.u == 0.0 {
                            String::new()
                        } else {
                            format!(" (from its rest u = {}: [{lo}, {hi}])", self.rest.u)
                        }
                    )
                }
                Unadmitted::EpisodeTooLong => {
                    format!("the run's episodes have {} samples", self.samples)
                }
                Unadmitted::FaultOutput => format!(
                    "the device's fault output lies outside the run's output limits [{}, {}]",
                    self.settings.limits[0], self.settings.limits[1]
                ),
            };
            return Err(Error::Link(format!(
                "the device does not adopt this run's loop: {what}; it takes {bounds}"
            )));
        }
        if !adoption.adopted {
            return Err(Error::Link(
                "the device neither adopted this run's loop nor said why".into(),
            ));
        }
        if !envelope.holds_setpoint(self.setpoint + self.rest.y) {
            return Err(Error::Link(format!(
                "the device does not adopt this run's loop: the run's setpoint is {}{}; it takes {bounds}",
                self.setpoint,
                if self.rest.y == 0.0 {
                    String::new()
                } else {
                    format!(
                        " (from its rest y = {}: {})",
                        self.rest.y,
                        self.setpoint + self.rest.y
                    )
                }
            )));
        }
        Ok(self.settings)
    }

    fn send(&mut self, bytes: &[u8]) -> Result<()> {
        self.count(|s| s.requests += 1);
        self.transport
            .send(bytes)
            .map_err(|e| Error::LinkLost(format!("sending to the device: {e}")))
    }

    /// Opens the lost link again (see [`Self::reconnecting`]); `why` is how
    /// it was lost.
    fn reconnect(&mut self, why: String) -> Result<()> {
        let Some(mut reopen) = self.reopen.take() else {
            return Err(Error::LinkLost(why));
        };
        let mut last = why.clone();
        let mut outcome = Err(());
        for _ in 0..self.timing.attempts {
            // A rebooting device or a restarting bridge needs a moment.
            std::thread::sleep(self.timing.timeout);
            // The device not being there yet is what a retry is for; a
            // device that answers for another loop is not.
            match reopen() {
                Ok(transport) => {
                    self.transport = transport;
                    self.frames = FrameStream::default();
                }
                Err(e) => {
                    last = e.to_string();
                    continue;
                }
            }
            match self.handshake() {
                Ok(()) => {
                    outcome = Ok(());
                    break;
                }
                Err(Error::LinkLost(e)) => last = e,
                Err(e) => {
                    self.reopen = Some(reopen);
                    return Err(e);
                }
            }
        }
        self.reopen = Some(reopen);
        match outcome {
            Ok(()) => {
                self.count(|s| s.reconnects += 1);
                Ok(())
            }
            Err(()) => Err(Error::LinkLost(format!(
                "{why}; not back after {} attempts {:?} apart ({last})",
                self.timing.attempts, self.timing.timeout
            ))),
        }
    }

    /// How long to wait for one episode's answer.
    fn episode_timeout(&self) -> Duration {
        if self.hello.paced {
            let episode = Duration::try_from_secs_f64(self.samples as f64 * self.sample_time)
                .unwrap_or(Duration::MAX);
            self.timing.timeout.saturating_add(episode)
        } else {
            self.timing.timeout
        }
    }

    /// Sends `request` (`what` `id`: an episode or an experiment) until
    /// an answer arrives that `complete` takes (`None`: incomplete, ask
    /// again), reopening a lost link in between; waits `timeout` for each,
    /// and takes no more than `limit` samples.
    fn exchange<T>(
        &mut self,
        request: &[u8],
        (what, id): (&str, u32),
        timeout: Duration,
        limit: usize,
        complete: impl Fn(Answer) -> Option<T>,
    ) -> Result<T> {
        for attempt in 0..self.timing.attempts {
            if attempt > 0 {
                self.count(|s| s.repeats += 1);
            }
            let deadline = deadline_after(timeout);
            match self
                .send(request)
                .and_then(|()| self.await_answer((what, id), deadline, limit))
            {
                Err(Error::LinkLost(why)) => self.reconnect(format!("{what} {id}: {why}"))?,
                Err(e) => return Err(e),
                Ok(answer) => {
                    if let Some(taken) = answer.and_then(&complete) {
                        return Ok(taken);
                    }
                }
            }
        }
        Err(Error::Link(format!(
            "{what} {id}: no complete answer in {} attempts",
            self.timing.attempts
        )))
    }

    /// Waits for `what` `id`'s samples (at most `limit`) and its end;
    /// `None`: ask again.
    fn await_answer(
        &mut self,
        (what, id): (&str, u32),
        deadline: Instant,
        limit: usize,
    ) -> Result<Option<Answer>> {
        let (mut y, mut u, mut filled) = (Vec::new(), Vec::new(), Vec::new());
        while let Some(received) = self.frames.next(&mut *self.transport, deadline)? {
            let response = match received {
                Ok(response) => response,
                Err(_) => {
                    self.count(|s| s.bad_frames += 1);
                    continue;
                }
            };
            let end = match response {
                Response::Hello(hello) => {
                    // A reset board announces itself with a new boot count:
                    // it lost the request. The same count is the answer to
                    // an earlier hello.
                    let reset = hello.boot_count != self.hello.boot_count;
                    self.accept_hello(&hello)?;
                    if reset {
                        return Ok(None);
                    }
                    continue;
                }
                Response::Samples(chunk) if chunk.id == id => {
                    let first = chunk.first as usize;
                    let end = first + chunk.y.len();
                    if chunk.y.len() != chunk.u.len() || end > limit {
                        continue;
                    }
                    if end > y.len() {
                        y.resize(end, f32::NAN);
                        u.resize(end, f32::NAN);
                        filled.resize(end, false);
                    }
                    y[first..end].copy_from_slice(&chunk.y);
                    u[first..end].copy_from_slice(&chunk.u);
                    filled[first..end].fill(true);
                    continue;
                }
                Response::Done(done) if done.id == id => End::Episode(done),
                Response::ExperimentDone(done) if done.id == id => End::Experiment(done),
                Response::Refused(refusal) => match refusal.reason {
                    // The link's faults: the request is sent again.
                    Reason::Framing | Reason::Checksum | Reason::Oversized => return Ok(None),
                    reason if refusal.id.is_none_or(|r| r == id) => {
                        // An image without the experiments, or without
                        // the load step, cannot read them.
                        let why = if what == "experiment" && reason == Reason::Malformed {
                            "it does not run the commissioning experiments (build its image with \
                             link-core's `experiments` feature)"
                        } else if self.load.is_some() && reason == Reason::Malformed {
                            "it does not apply a load step ([objective] load; build its image \
                             with link-core's `load-step` feature)"
                        } else {
                            describe(reason)
                        };
                        return Err(Error::Link(format!(
                            "the device refused {what} {id}: {why}"
                        )));
                    }
                    _ => continue,
                },
                // An earlier request's answer, late.
                _ => continue,
            };
            return Ok(Some(Answer { y, u, filled, end }));
        }
        Ok(None)
    }

    fn episode(
        &self,
        gains: Gains,
        y: Vec<f32>,
        u: Vec<f32>,
        done: &EpisodeDone,
    ) -> Result<Episode> {
        let record = done.record;
        let [kp, ti, td] = done.explored;
        let explored = Gains::new(kp, ti, td)?;
        let implemented = if record.switched_at.is_some() {
            self.tables()?.baseline()
        } else {
            explored
        };
        // The baseline runs in place of gains the controller cannot run,
        // and only then.
        let tables = self.tables()?;
        if explored != gains && (explored != tables.baseline() || tables.runs(gains)) {
            return Err(Error::Link(format!(
                "the device ran other gains than asked for in episode {}",
                done.id
            )));
        }
        self.check_answer(&y, &u, done)?;
        Ok(Episode::from_trajectories(
            self.setpoint,
            self.sample_time,
            y,
            u,
            record,
            explored,
            implemented,
        ))
    }
}

impl DeviceRunner {
    /// What a controller under the supervisor can have reported: a running
    /// reward that is a mean square, a switch inside the episode with the
    /// running reward that caused it, no more faults than samples, every
    /// output within the loop's limits. A device that answers otherwise is
    /// broken or is not running this loop: its episode is not learnt from.
    fn check_answer(&self, y: &[f32], u: &[f32], done: &EpisodeDone) -> Result<()> {
        let r = done.record;
        let wrong = |what: String| {
            Err(Error::Link(format!(
                "episode {}: the device answered {what}; its episode is not used",
                done.id
            )))
        };
        let mean_square = |v: f32| v >= 0.0; // NaN fails; +∞ is a diverged loop's
        if !mean_square(r.running_reward) {
            return wrong(format!(
                "a running reward of {}, which is no mean square",
                r.running_reward
            ));
        }
        match (r.switched_at, r.reward_at_switch) {
            (Some(n), _) if n as usize >= self.samples => {
                return wrong(format!(
                    "a switch at sample {n} of an episode of {} samples",
                    self.samples
                ));
            }
            (Some(_), Some(rr)) if !mean_square(rr) => {
                return wrong(format!("a running reward of {rr} at its switch"));
            }
            (Some(_), None) | (None, Some(_)) => {
                return wrong(
                    "a switch without the running reward at it, or one without the other".into(),
                );
            }
            _ => {}
        }
        if u32::from(r.faults) > r.samples {
            return wrong(format!("{} faulted samples of {}", r.faults, r.samples));
        }
        // The running reward is the mean square of the errors the device
        // sent (those after a load step weighed as asked): summed again
        // here in f64 over the finite samples, it may differ only by the
        // f32 sum's rounding (SEMANTICS §5: under 1 % up to 2²⁰ samples; 2 %
        // allowed, and what an error below 1e-30 is).
        let setpoint = f64::from(self.setpoint);
        let weight = |n: usize| match self.load {
            Some(load) if n >= load.from as usize => f64::from(load.weight),
            _ => 1.0,
        };
        let squares: f64 = y
            .iter()
            .enumerate()
            .filter(|(_, v)| v.is_finite())
            .map(|(n, &v)| weight(n) * (setpoint - f64::from(v)).powi(2))
            .sum();
        let recomputed = squares / self.samples as f64;
        let reported = f64::from(r.running_reward);
        if reported.is_finite() && (reported - recomputed).abs() > 0.02 * recomputed.max(1e-30) {
            return wrong(format!(
                "a running reward of {reported}, where the samples it sent give {recomputed:.6e}"
            ));
        }
        let limits = self.tables()?.limits();
        if let Some((k, v)) = u
            .iter()
            .enumerate()
            .find(|&(_, &v)| !(limits.min()..=limits.max()).contains(&v))
        {
            return wrong(format!(
                "an output of {v} at sample {k}, outside the loop's limits [{}, {}]",
                limits.min(),
                limits.max()
            ));
        }
        Ok(())
    }
}

impl EpisodeRunner for DeviceRunner {
    fn run_episode(&mut self, gains: Gains) -> Result<Episode> {
        let started = Instant::now();
        let table = table_bytes(self.tables()?, gains)?;
        let id = self.next_id;
        let episode = RunEpisode {
            id,
            setpoint: self.setpoint,
            supervised: self.supervised,
            bumpless_switch: self.bumpless_switch,
            table: &table,
        };
        let request = frame(
            self.version,
            &match self.load {
                None => Request::RunEpisode(episode),
                Some(load) => Request::RunLoadEpisode(RunLoadEpisode { episode, load }),
            },
        )?;
        let samples = self.samples;
        let (y, u, done) = self.exchange(
            &request,
            ("episode", id),
            self.episode_timeout(),
            samples,
            |a| match a.end {
                End::Episode(done)
                    if done.record.samples as usize == samples && a.holds(samples) =>
                {
                    Some((a.y, a.u, done))
                }
                _ => None,
            },
        )?;
        let episode = self.episode(gains, y, u, &done)?;
        self.next_id = id.wrapping_add(1);
        self.count(|s| {
            s.episodes += 1;
            s.cached += u64::from(done.cached);
            s.wall_s += started.elapsed().as_secs_f64();
        });
        Ok(episode)
    }
}

/// A device's answer to an experiment: its end and its record.
#[derive(Clone, Debug, PartialEq)]
pub struct ExperimentRecord {
    /// How it ended.
    pub done: ExperimentDone,
    /// The recorded measurements, oldest first.
    pub y: Vec<f32>,
    /// The recorded outputs.
    pub u: Vec<f32>,
}

impl DeviceRunner {
    /// The protocol version the link speaks.
    pub fn version(&self) -> u8 {
        self.version
    }

    /// Runs `relay` on the device (a relay test, or of amplitude 0 a bump;
    /// numbered by the link) and waits for its record and end, sending it
    /// again as an episode request is (a repeat is answered from the
    /// device's cache).
    ///
    /// # Errors
    /// [`Error::Link`] for a device of protocol < 6, a refusal, no complete
    /// answer; [`Error::LinkLost`] as for an episode.
    pub fn run_experiment(&mut self, relay: RelayConfig) -> Result<ExperimentRecord> {
        if self.version < 6 {
            return Err(Error::Link(format!(
                "the device speaks protocol version {}: the commissioning relay needs 6 \
                 (flash a firmware built with link-core's `experiments` feature of protocol 6)",
                self.version
            )));
        }
        let id = self.next_id;
        let budget = relay.samples();
        let bytes = relay.to_bytes();
        let request = frame(
            self.version,
            &Request::RunRelay(RunRelay { id, relay: &bytes }),
        )?;
        let paced = if self.hello.paced {
            Duration::try_from_secs_f64(f64::from(budget) * self.sample_time)
                .unwrap_or(Duration::MAX)
        } else {
            Duration::ZERO
        };
        let record = self.exchange(
            &request,
            ("experiment", id),
            self.timing.timeout.saturating_add(paced),
            self.hello.max_samples as usize,
            |a| match a.end {
                End::Experiment(done) if a.holds(done.samples as usize) => {
                    let n = done.samples as usize;
                    let (mut y, mut u) = (a.y, a.u);
                    y.truncate(n);
                    u.truncate(n);
                    Some(ExperimentRecord { done, y, u })
                }
                _ => None,
            },
        )?;
        self.next_id = id.wrapping_add(1);
        Ok(record)
    }
}

/// How a device's answer ended.
#[derive(Clone, Copy, Debug)]
enum End {
    Episode(EpisodeDone),
    Experiment(ExperimentDone),
}

/// A device's answer to one request: the samples that arrived and its end.
struct Answer {
    y: Vec<f32>,
    u: Vec<f32>,
    filled: Vec<bool>,
    end: End,
}

impl Answer {
    /// Whether samples `0..n` have all arrived.
    fn holds(&self, n: usize) -> bool {
        self.filled.get(..n).is_some_and(|f| f.iter().all(|&v| v))
    }
}

/// `timeout` from now; a year when it is longer than the clock can count.
fn deadline_after(timeout: Duration) -> Instant {
    let now = Instant::now();
    now.checked_add(timeout)
        .unwrap_or_else(|| now + Duration::from_secs(365 * 86_400))
}

/// A request as one frame.
fn frame(version: u8, request: &Request<'_>) -> Result<Vec<u8>> {
    let mut wire = [0u8; MAX_FRAME + 1];
    let len = encode_as(version, request, &mut wire)
        .map_err(|e| Error::Link(format!("cannot frame the request: {e}")))?;
    Ok(wire[..len].to_vec())
}

/// Bytes from the transport cut into decoded frames.
#[derive(Default)]
struct FrameStream {
    reader: FrameReader<MAX_FRAME>,
    decoded: VecDeque<std::result::Result<Response, Reason>>,
}

impl FrameStream {
    /// The next frame, decoded or refused; `None` once `deadline` passed.
    fn next(
        &mut self,
        transport: &mut dyn Transport,
        deadline: Instant,
    ) -> Result<Option<std::result::Result<Response, Reason>>> {
        let mut buffer = [0u8; 4096];
        loop {
            if let Some(frame) = self.decoded.pop_front() {
                return Ok(Some(frame));
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            let n = transport
                .receive(&mut buffer, deadline - now)
                .map_err(|e| Error::LinkLost(format!("receiving from the device: {e}")))?;
            for &byte in &buffer[..n] {
                if let Some(frame) = self.reader.push(byte) {
                    self.decoded.push_back(frame.and_then(decode::<Response>));
                }
            }
        }
    }
}

/// A loop whose episodes only the simulator can run as the config says:
/// checked before a device run writes anything.
///
/// # Errors
/// [`Error::Invalid`] naming the key.
pub fn refuse_simulator_only(definition: &LoopDefinition) -> Result<()> {
    let setup = &definition.setup;
    // `[objective] load` is the one load step a device applies (protocol
    // 5); any other disturbance is the simulator's.
    let why = if definition.effort.is_some() {
        Some(
            "[objective] effort adds the gains' noise amplification on the model to each episode's cost, which a device's episode does not measure: tune it on the simulator or a plant: loop",
        )
    } else if definition.tuned_form.any() {
        Some(
            "[controller] \"tuned\" chooses the form on the model after the run, a form the device never ran: fix setpoint_weight and derivative_filter for a device run",
        )
    } else if setup.noise.is_some() {
        Some(
            "[loop] noise_std is the simulator's measurement noise; a device's measurements carry their own",
        )
    } else if setup.disturbance.is_some() && definition.objective.is_none() {
        Some("a load disturbance is the simulator's; a device's process has its own")
    } else if setup.direction.sign() < 0.0 {
        Some("a reverse-acting loop: invert the measurement on the device")
    } else {
        None
    };
    match why {
        Some(why) => Err(Error::invalid(format!("--loop on a device: {why}"))),
        None => Ok(()),
    }
}

/// The first settings that differ, in words.
fn settings_difference(device: &LoopSettings, run: &LoopSettings) -> String {
    let fields = [
        ("Δt", vec![device.sample_time], vec![run.sample_time]),
        ("output limits", device.limits.to_vec(), run.limits.to_vec()),
        ("ranges", device.ranges.to_vec(), run.ranges.to_vec()),
        ("baseline", device.baseline.to_vec(), run.baseline.to_vec()),
        ("R_bmk", vec![device.benchmark_mse], vec![run.benchmark_mse]),
        ("λ", vec![device.lambda], vec![run.lambda]),
    ];
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for (name, d, r) in fields {
        if bits(&d) != bits(&r) {
            return format!("{name} {d:?} on the device, {r:?} in the run");
        }
    }
    format!(
        "T {} samples on the device, {} in the run",
        device.episode_len, run.episode_len
    )
}

fn describe(reason: Reason) -> &'static str {
    match reason {
        Reason::Framing => "not a frame",
        Reason::Checksum => "bad checksum",
        Reason::Version => "another protocol version",
        Reason::Malformed => "not a request it knows (another protocol version?)",
        Reason::Oversized => "frame too long",
        Reason::Table => "the gain table fails its checks",
        Reason::Settings => "the table was made for another loop",
        Reason::NotOneEntry => "the table has more than one entry",
        Reason::Rule => "its firmware does not run this supervisor rule",
        Reason::Setpoint => "the setpoint is not finite, or outside the device's band",
        Reason::Experiment => {
            "it cannot run the experiment as asked (outputs outside its limits, a budget too small) or does not run experiments"
        }
        Reason::Load => {
            "the load step does not start inside the episode, is not finite, or weighs the errors after it by no positive weight"
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::SimulatedRunner;
    use link_core::{EpisodeServer, ServerConfig, encode};
    use pid_core::PidConfig;
    use sim::StandIn;
    use std::io;
    use supervisor_core::{AnyRule, EpisodeRecord, SupervisorConfig};

    fn definition() -> LoopDefinition {
        // The paper's loop, Case 2, its noise seeded as `tune --seed 1`'s.
        loop_file::LoopFile {
            noise_seed: 1,
            ..loop_file::LoopFile::default()
        }
        .resolve(sim::Case::Two)
        .unwrap()
    }

    /// The episode server in this process, behind a transport: what the
    /// host sends goes to it, what it answers comes back.
    struct InProcess {
        server: EpisodeServer<'static, AnyRule, 256>,
        process: StandIn<sim::DiscretePlant<2, 16>>,
        answers: VecDeque<u8>,
    }

    impl InProcess {
        fn new(definition: &LoopDefinition) -> Self {
            Self::booted(definition, 1)
        }

        /// The device after `boot_count` boots: its cache empty.
        fn booted(definition: &LoopDefinition, boot_count: u32) -> Self {
            Self::with_envelope(definition, boot_count, None)
        }

        /// A device of `definition`'s loop that adopts a host's inside
        /// `envelope`.
        fn with_envelope(
            definition: &LoopDefinition,
            boot_count: u32,
            envelope: Option<link_core::Envelope>,
        ) -> Self {
            let tables = loop_table(definition).unwrap();
            let table: &'static [u8] = table_bytes(&tables, definition.setup.baseline)
                .unwrap()
                .leak();
            let view = GainTableView::new(table).unwrap();
            let pid: &'static PidConfig = Box::leak(Box::new(
                PidConfig::new(view.limits(), view.sample_time()).unwrap(),
            ));
            let supervisor: &'static SupervisorConfig =
                Box::leak(Box::new(SupervisorConfig::from_table(&view).unwrap()));
            let server = EpisodeServer::new(ServerConfig {
                pid,
                supervisor,
                settings: LoopSettings::of_table(&view),
                envelope,
                build_id: 7,
                boot_count,
                idle_setpoint: 0.0,
                paced: false,
            })
            .unwrap();
            let plant = sim::PlantModel::paper()
                .discretize(1.0)
                .unwrap()
                .plant()
                .unwrap();
            Self {
                server,
                process: StandIn(plant),
                answers: VecDeque::new(),
            }
        }
    }

    impl Transport for InProcess {
        fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
            let mut out = Vec::new();
            for &b in bytes {
                let Ok(_) = self.server.receive(b, &mut self.process, &mut out);
            }
            self.answers.extend(out);
            Ok(())
        }
        fn receive(&mut self, buffer: &mut [u8], _: Duration) -> io::Result<usize> {
            let n = buffer.len().min(self.answers.len());
            for (slot, byte) in buffer.iter_mut().zip(self.answers.drain(..n)) {
                *slot = byte;
            }
            Ok(n)
        }
    }

    /// A device whose link is gone after `sends` requests were answered:
    /// the next request is not, and its answer's read fails as a closed
    /// socket's does.
    struct Dies {
        device: InProcess,
        sends: usize,
    }

    impl Transport for Dies {
        fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
            if self.sends > 0 {
                self.device.send(bytes)?;
            }
            self.sends = self.sends.saturating_sub(1);
            Ok(())
        }
        fn receive(&mut self, buffer: &mut [u8], timeout: Duration) -> io::Result<usize> {
            match self.device.receive(buffer, timeout)? {
                0 if self.sends == 0 => Err(io::Error::new(io::ErrorKind::UnexpectedEof, "closed")),
                n => Ok(n),
            }
        }
    }

    #[test]
    fn a_lost_link_is_opened_again_and_the_episode_sent_again() {
        let definition = definition();
        // The hello, the check of the run's table and two episodes, then the
        // link is gone; the device comes back rebooted (boot 2, its cache
        // empty).
        let dying = Dies {
            device: InProcess::new(&definition),
            sends: 4,
        };
        let reopened = definition.clone();
        let mut boots = 1;
        let mut link = DeviceRunner::connect(Box::new(dying), &definition, 0, quick())
            .unwrap()
            .reconnecting(Box::new(move || {
                boots += 1;
                Ok(Box::new(InProcess::booted(&reopened, boots)) as Box<dyn Transport>)
            }));
        let mut simulated = SimulatedRunner::new(&definition).unwrap();
        for kp in [4.0, 5.0, 6.0, 7.0] {
            let gains = Gains::new(kp, 9.0, 5.0).unwrap();
            assert_eq!(
                link.run_episode(gains).unwrap(),
                simulated.run_episode(gains).unwrap()
            );
        }
        let stats = link.stats();
        let stats = stats.lock().unwrap();
        assert_eq!((stats.episodes, stats.reconnects, stats.resets), (4, 1, 1));
        assert_eq!(stats.last_hello.as_ref().unwrap().boot_count, 2);
    }

    #[test]
    fn a_link_that_stays_lost_stops_the_run_as_a_link_error() {
        let definition = definition();
        // The hello and the check of the run's table are answered, then
        // nothing.
        let dying = || Dies {
            device: InProcess::new(&definition),
            sends: 2,
        };
        let gains = definition.setup.baseline;
        let e = DeviceRunner::connect(Box::new(dying()), &definition, 0, quick())
            .unwrap()
            .run_episode(gains)
            .unwrap_err();
        assert!(matches!(e, Error::LinkLost(_)) && e.is_link(), "{e}");
        let e = DeviceRunner::connect(Box::new(dying()), &definition, 0, quick())
            .unwrap()
            .reconnecting(Box::new(|| Err(Error::Link("connection refused".into()))))
            .run_episode(gains)
            .unwrap_err();
        let text = e.to_string();
        assert!(e.is_link(), "{text}");
        assert!(
            text.contains("not back after 3 attempts") && text.contains("connection refused"),
            "{text}"
        );
    }

    #[test]
    fn the_parts_of_a_resumed_run_add_up_and_a_reboot_between_them_counts() {
        let hello = |boot_count| HelloJson {
            protocol: PROTOCOL_VERSION,
            build_id: "00000007".into(),
            boot_count,
            max_samples: 256,
            paced: false,
        };
        let first = LinkStats {
            first_hello: Some(hello(1)),
            last_hello: Some(hello(1)),
            episodes: 21,
            requests: 25,
            parts: 1,
            ..LinkStats::default()
        };
        let second = LinkStats {
            first_hello: Some(hello(2)),
            last_hello: Some(hello(2)),
            episodes: 20,
            requests: 20,
            reconnects: 1,
            parts: 1,
            ..LinkStats::default()
        };
        let both = first.then(&second, Some("device link lost: gone".into()));
        assert_eq!((both.episodes, both.requests, both.parts), (41, 45, 2));
        assert_eq!((both.resets, both.reconnects), (1, 1));
        assert_eq!(both.first_hello, Some(hello(1)));
        assert_eq!(both.last_hello, Some(hello(2)));
        assert_eq!(both.earlier_stops, ["device link lost: gone"]);
        // The same boot on both sides: no reset.
        assert_eq!(first.then(&first, None).resets, 0);
    }

    fn relay_request(definition: &LoopDefinition) -> RelayConfig {
        // Around the operating point at the bias (the paper's plant holds
        // y = 7.5 at u = 25).
        let relay = RelayConfig::new(25.0, 10.0, 4000)
            .around(7.5, 0.05)
            .with_lead(0.3)
            .recording_from(4000 - 256);
        if definition.setup.direction.sign() < 0.0 {
            relay.reverse_acting()
        } else {
            relay
        }
    }

    #[test]
    fn a_relay_over_the_link_is_the_relay_run_on_the_process_itself() {
        let definition = definition();
        let asked = relay_request(&definition);
        let mut link = DeviceRunner::connect(
            Box::new(InProcess::new(&definition)),
            &definition,
            0,
            quick(),
        )
        .unwrap();
        assert_eq!(link.version(), PROTOCOL_VERSION);
        let record = link.run_experiment(asked).unwrap();
        // The same relay, run here on the same stand-in plant from its
        // start.
        let mut plant = InProcess::new(&definition).process;
        link_core::Process::start_episode(&mut plant);
        let (mut ys, mut us) = (vec![0.0; 256], vec![0.0; 256]);
        let mut relay =
            commission_core::Relay::new(&asked, definition.setup.limits, &mut ys, &mut us).unwrap();
        let recorded = loop {
            let sample = relay.update(link_core::Process::measure(&mut plant));
            link_core::Process::actuate(&mut plant, sample.output);
            match sample.progress {
                commission_core::Progress::Running => {}
                commission_core::Progress::Done(n) => break n,
                other => panic!("{other:?}"),
            }
        };
        assert_eq!((record.done.ran, record.done.samples), (4000, recorded));
        assert_eq!(record.done.outcome, link_core::ExperimentOutcome::Ran);
        assert_eq!(record.y.len(), 256);
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&record.y), bits(&ys));
        assert_eq!(bits(&record.u), bits(&us));
        // It switched: both outputs in the record.
        assert!(
            record.u.contains(&35.0) && record.u.contains(&15.0),
            "{:?}",
            record.u
        );
        // A repeat of the same request is the cache's.
        link.next_id = 0;
        let again = link.run_experiment(asked).unwrap();
        assert!(again.done.cached);
        assert_eq!(again.y, record.y);
        // An amplitude the limits do not hold is refused, with the reason.
        let e = link
            .run_experiment(RelayConfig::new(25.0, 1000.0, 4000))
            .unwrap_err()
            .to_string();
        assert!(e.contains("cannot run the experiment"), "{e}");
    }

    /// A device of protocol 1: frames of a newer version refused as such,
    /// the rest served by the in-process device.
    struct Version1(InProcess);

    impl Transport for Version1 {
        fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
            // The version byte is the first byte under COBS: decode to see it.
            let mut raw = bytes[..bytes.len() - 1].to_vec();
            let len = cobs::decode_in_place(&mut raw).unwrap();
            if raw[..len][0] > 1 {
                let refusal = Response::Refused(link_core::Refusal {
                    id: None,
                    reason: Reason::Version,
                });
                let mut wire = [0u8; MAX_FRAME + 1];
                let n = encode_as(1, &refusal, &mut wire).unwrap();
                self.0.answers.extend(&wire[..n]);
                return Ok(());
            }
            self.0.send(bytes)
        }
        fn receive(&mut self, buffer: &mut [u8], timeout: Duration) -> io::Result<usize> {
            self.0.receive(buffer, timeout)
        }
    }

    #[test]
    fn a_device_of_protocol_1_is_spoken_to_in_1_and_runs_episodes_not_experiments() {
        let definition = definition();
        let mut link = DeviceRunner::connect(
            Box::new(Version1(InProcess::new(&definition))),
            &definition,
            0,
            quick(),
        )
        .unwrap();
        assert_eq!(link.version(), 1);
        let mut simulated = SimulatedRunner::new(&definition).unwrap();
        let gains = definition.setup.baseline;
        assert_eq!(
            link.run_episode(gains).unwrap(),
            simulated.run_episode(gains).unwrap()
        );
        let e = link
            .run_experiment(relay_request(&definition))
            .unwrap_err()
            .to_string();
        assert!(e.contains("protocol version 1"), "{e}");
        // Another loop than the device's: one of protocol 1 adopts none.
        let device = Version1(InProcess::with_envelope(&definition, 1, Some(ENVELOPE)));
        let e = DeviceRunner::connect(Box::new(device), &other_loop(), 0, quick())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("another loop than this run's config: output limits")
                && e.contains("it speaks protocol 1"),
            "{e}"
        );
    }

    /// Answers every request with `answer`.
    struct Scripted(Vec<u8>, bool);

    impl Transport for Scripted {
        fn send(&mut self, _: &[u8]) -> io::Result<()> {
            self.1 = true;
            Ok(())
        }
        fn receive(&mut self, buffer: &mut [u8], _: Duration) -> io::Result<usize> {
            if !std::mem::take(&mut self.1) {
                return Ok(0);
            }
            buffer[..self.0.len()].copy_from_slice(&self.0);
            Ok(self.0.len())
        }
    }

    fn quick() -> LinkTiming {
        LinkTiming {
            timeout: Duration::from_millis(20),
            attempts: 3,
        }
    }

    /// The paper plant's board envelope: its `Δt`, the paper's actuator,
    /// setpoints within ±50.
    const ENVELOPE: link_core::Envelope = link_core::Envelope {
        sample_time: 1.0,
        limits: [-20.0, 100.0],
        setpoints: [-50.0, 50.0],
    };

    /// Another loop on the paper's plant: a shorter episode, narrower
    /// output limits, another baseline (and so another `R_bmk`).
    fn other_loop() -> LoopDefinition {
        let mut other = definition();
        other.setup.test.samples = 150;
        other.setup.limits = pid_core::OutputLimits::new(-10.0, 60.0).unwrap();
        other.setup.baseline = Gains::new(2.0, 12.0, 1.0).unwrap();
        other
    }

    #[test]
    fn a_device_with_an_envelope_adopts_the_runs_loop_and_again_after_a_reboot() {
        let own = definition();
        let other = other_loop();
        // The hello, the adoption and two episodes, then the link is gone;
        // the device comes back rebooted into its own loop.
        let dying = Dies {
            device: InProcess::with_envelope(&own, 1, Some(ENVELOPE)),
            sends: 4,
        };
        let mut boots = 1;
        let mut link = DeviceRunner::connect(Box::new(dying), &other, 0, quick())
            .unwrap()
            .reconnecting(Box::new(move || {
                boots += 1;
                Ok(
                    Box::new(InProcess::with_envelope(&own, boots, Some(ENVELOPE)))
                        as Box<dyn Transport>,
                )
            }));
        let mut simulated = SimulatedRunner::new(&other).unwrap();
        for kp in [2.0, 3.0, 4.0, 5.0] {
            let gains = Gains::new(kp, 10.0, 1.0).unwrap();
            let episode = link.run_episode(gains).unwrap();
            assert_eq!(episode.y.len(), 150);
            assert_eq!(episode, simulated.run_episode(gains).unwrap());
        }
        let stats = link.stats();
        let stats = stats.lock().unwrap();
        assert_eq!((stats.episodes, stats.reconnects, stats.resets), (4, 1, 1));
        assert_eq!(stats.adoptions, 2, "at the start and after the reboot");
    }

    #[test]
    fn a_loop_outside_the_devices_envelope_is_refused_naming_the_bound() {
        let own = definition();
        let connect = |run: &LoopDefinition, envelope| {
            let device = InProcess::with_envelope(&own, 1, envelope);
            DeviceRunner::connect(Box::new(device), run, 0, quick())
                .unwrap_err()
                .to_string()
        };
        let mut wide = other_loop();
        wide.setup.limits = pid_core::OutputLimits::new(-30.0, 60.0).unwrap();
        let e = connect(&wide, Some(ENVELOPE));
        assert!(
            e.contains("does not adopt this run's loop: the run's output limits [-30, 60]")
                && e.contains("outputs within [-20, 100], setpoints within [-50, 50], T ≤ 256"),
            "{e}"
        );
        let mut long = other_loop();
        long.setup.test.samples = 300;
        let e = connect(&long, Some(ENVELOPE));
        assert!(
            e.contains("the device holds episodes of 256 samples, the run's have 300"),
            "{e}"
        );
        let mut high = other_loop();
        high.setup.test.setpoint = 70.0;
        let e = connect(&high, Some(ENVELOPE));
        assert!(e.contains("the run's setpoint is 70"), "{e}");
        let e = connect(&other_loop(), None);
        assert!(
            e.contains("adopts none") && e.contains("output limits [-20.0, 100.0] on the device"),
            "{e}"
        );
    }

    /// What a hello cannot say, the law's form, is checked at the
    /// connection by a device of protocol 3: a run with a setpoint weight
    /// on a device of the plain law is refused before its first episode.
    #[test]
    fn a_device_of_another_law_is_refused_before_the_first_episode() {
        let device = definition();
        let mut weighted = definition();
        weighted.setup.controller = pid_core::ControllerSettings {
            setpoint_weight: 0.6,
            derivative_filter: 0.0,
        };
        for envelope in [None, Some(ENVELOPE)] {
            let e = DeviceRunner::connect(
                Box::new(InProcess::with_envelope(&device, 1, envelope)),
                &weighted,
                0,
                quick(),
            )
            .unwrap_err()
            .to_string();
            assert!(
                e.contains("refuses this run's loop before its first episode")
                    && e.contains("controller-form"),
                "{e}"
            );
        }
    }

    #[test]
    fn episodes_over_the_link_are_the_simulators() {
        let definition = definition();
        let device = InProcess::new(&definition);
        let mut link = DeviceRunner::connect(Box::new(device), &definition, 0, quick()).unwrap();
        let mut simulated = SimulatedRunner::new(&definition).unwrap();
        for gains in [
            definition.setup.baseline,
            Gains::new(9.5, 2.0, 0.5).unwrap(),
            Gains::new(2.0, 12.0, 1.0).unwrap(),
        ] {
            assert_eq!(
                link.run_episode(gains).unwrap(),
                simulated.run_episode(gains).unwrap()
            );
        }
        let stats = link.stats();
        let stats = stats.lock().unwrap();
        assert_eq!((stats.episodes, stats.repeats, stats.bad_frames), (3, 0, 0));
        assert_eq!(stats.first_hello.as_ref().unwrap().build_id, "00000007");
    }

    /// The paper's loop with `[objective] load = 1`: a 120-sample step,
    /// then the load step, 240 samples in all.
    fn load_weighted() -> LoopDefinition {
        let mut file = loop_file::LoopFile {
            noise_seed: 1,
            ..loop_file::LoopFile::default()
        };
        file.control.samples = Some(120);
        file.objective.load = Some(1.0);
        file.resolve(sim::Case::Two).unwrap()
    }

    #[test]
    fn a_load_weighted_loops_episodes_over_the_link_are_the_simulators() {
        let definition = load_weighted();
        let load = definition.setup.disturbance.unwrap();
        assert_eq!((load.start, definition.setup.test.samples), (120, 240));
        assert!(load.weight != 1.0 && load.magnitude != 0.0);
        let device = InProcess::new(&definition);
        let mut link = DeviceRunner::connect(Box::new(device), &definition, 0, quick()).unwrap();
        assert_eq!(link.version(), PROTOCOL_VERSION);
        let mut simulated = SimulatedRunner::new(&definition).unwrap();
        for gains in [
            definition.setup.baseline,
            Gains::new(9.5, 2.0, 0.5).unwrap(),
            Gains::new(2.0, 12.0, 1.0).unwrap(),
        ] {
            let (on_device, on_model) = (
                link.run_episode(gains).unwrap(),
                simulated.run_episode(gains).unwrap(),
            );
            assert_eq!(on_device, on_model);
            assert_eq!(on_device.y.len(), 240);
        }
        // The plain loop's episode is another: the step and its weight are
        // in the device's.
        let mut plain = SimulatedRunner::new(&super::tests::definition()).unwrap();
        let baseline = definition.setup.baseline;
        assert_ne!(
            link.run_episode(baseline).unwrap().record.running_reward,
            plain.run_episode(baseline).unwrap().record.running_reward
        );
    }

    #[test]
    fn a_load_weighted_loop_needs_a_device_of_protocol_5() {
        let definition = load_weighted();
        let tables = loop_table(&definition).unwrap();
        let table = table_bytes(&tables, definition.setup.baseline).unwrap();
        let settings = LoopSettings::of_table(&GainTableView::new(&table).unwrap());
        let e = DeviceRunner::connect(
            Box::new(Scripted(hello_frame(4, settings, 256), false)),
            &definition,
            0,
            quick(),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("a load step in each episode ([objective] load), which a device of protocol 4 does not apply")
                && e.contains("`load-step` feature"),
            "{e}"
        );
    }

    fn hello_frame(protocol: u8, settings: LoopSettings, max_samples: u32) -> Vec<u8> {
        let mut wire = [0u8; MAX_FRAME + 1];
        let hello = Response::Hello(Hello {
            protocol,
            build_id: 1,
            boot_count: 1,
            max_samples,
            paced: false,
            settings,
        });
        let len = encode(&hello, &mut wire).unwrap();
        wire[..len].to_vec()
    }

    fn connect_error(transport: impl Transport + 'static) -> String {
        DeviceRunner::connect(Box::new(transport), &definition(), 0, quick())
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn another_protocol_another_loop_a_short_buffer_or_silence_are_named() {
        let definition = definition();
        let tables = loop_table(&definition).unwrap();
        let table = table_bytes(&tables, definition.setup.baseline).unwrap();
        let settings = LoopSettings::of_table(&GainTableView::new(&table).unwrap());
        let e = connect_error(Scripted(
            hello_frame(PROTOCOL_VERSION + 1, settings, 256),
            false,
        ));
        assert!(
            e.contains(&format!("protocol version {}", PROTOCOL_VERSION + 1)),
            "{e}"
        );
        let other = LoopSettings {
            lambda: 2.0,
            ..settings
        };
        let e = connect_error(Scripted(hello_frame(3, other, 256), false));
        assert!(e.contains("did not answer the run's loop"), "{e}");
        // A loop at an operating point on a device that cannot take one.
        let mut at_rest = definition.clone();
        at_rest.rest = [10.0, 21.5];
        let e = DeviceRunner::connect(
            Box::new(Scripted(hello_frame(3, settings, 256), false)),
            &at_rest,
            0,
            quick(),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains(
                "operating point u = 10, y = 21.5 (loop.rest), which a device of protocol 3"
            ),
            "{e}"
        );
        let e = connect_error(Scripted(hello_frame(1, settings, 100), false));
        assert!(e.contains("episodes of 100 samples"), "{e}");
        let e = connect_error(Scripted(Vec::new(), false));
        assert!(e.contains("did not answer a hello in 3 attempts"), "{e}");
    }

    #[test]
    fn a_loop_only_the_simulator_has_is_refused_before_connecting() {
        let mut noisy = definition();
        noisy.setup.noise = Some(sim::Noise {
            std_dev: 0.1,
            seed: 1,
        });
        let e = connect_error_for(&noisy);
        assert!(e.contains("noise_std"), "{e}");
    }

    /// The episode server in this process whose every `Done` is rewritten
    /// by `lie` before the host reads it: a broken or foreign device.
    struct Lying {
        honest: InProcess,
        lie: fn(&mut EpisodeDone, &mut heapless::Vec<f32, { link_core::CHUNK_SAMPLES }>),
    }

    impl Transport for Lying {
        fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
            self.honest.send(bytes)?;
            let answers: Vec<u8> = self.honest.answers.drain(..).collect();
            // Each frame ends at its 0 byte: decoded, rewritten, encoded.
            for frame in answers.split_inclusive(|&b| b == 0) {
                let mut body = frame[..frame.len() - 1].to_vec();
                let mut response = decode::<Response>(&mut body).unwrap();
                let mut no_u = heapless::Vec::new();
                match &mut response {
                    Response::Done(done) => (self.lie)(done, &mut no_u),
                    Response::Samples(chunk) => {
                        let mut done = EpisodeDone {
                            id: chunk.id,
                            cached: false,
                            explored: [0.0; 3],
                            record: EpisodeRecord {
                                switched_at: None,
                                reward_at_switch: None,
                                running_reward: 0.0,
                                samples: 0,
                                faults: 0,
                                failed: false,
                            },
                        };
                        (self.lie)(&mut done, &mut chunk.u);
                    }
                    _ => {}
                }
                let mut wire = [0u8; MAX_FRAME + 1];
                let len = encode(&response, &mut wire).unwrap();
                self.honest.answers.extend(&wire[..len]);
            }
            Ok(())
        }
        fn receive(&mut self, buffer: &mut [u8], timeout: Duration) -> io::Result<usize> {
            self.honest.receive(buffer, timeout)
        }
    }

    /// What `run_episode` says of a device whose answers `lie` rewrites.
    fn lied(
        lie: fn(&mut EpisodeDone, &mut heapless::Vec<f32, { link_core::CHUNK_SAMPLES }>),
        gains: Gains,
    ) -> String {
        let definition = definition();
        let device = Lying {
            honest: InProcess::new(&definition),
            lie,
        };
        let mut link = DeviceRunner::connect(Box::new(device), &definition, 0, quick()).unwrap();
        link.run_episode(gains).unwrap_err().to_string()
    }

    #[test]
    fn answers_no_controller_can_give_are_refused() {
        let asked = Gains::new(9.5, 2.0, 0.5).unwrap();
        let e = lied(|d, _| d.record.running_reward = -5.0, asked);
        assert!(
            e.contains("a running reward of -5, which is no mean square"),
            "{e}"
        );
        let e = lied(|d, _| d.record.running_reward = f32::NAN, asked);
        assert!(e.contains("running reward of NaN"), "{e}");
        let e = lied(
            |d, _| {
                d.record.switched_at = Some(u32::MAX);
                d.record.reward_at_switch = Some(20.0);
            },
            asked,
        );
        assert!(
            e.contains("a switch at sample 4294967295 of an episode of 200"),
            "{e}"
        );
        let e = lied(
            |d, _| {
                d.record.switched_at = Some(5);
                d.record.reward_at_switch = None;
            },
            asked,
        );
        assert!(e.contains("a switch without the running reward"), "{e}");
        // A running reward that is not the samples' mean square.
        let e = lied(|d, _| d.record.running_reward *= 0.5, asked);
        assert!(e.contains("where the samples it sent give"), "{e}");
        let e = lied(|d, _| d.record.faults = u16::MAX, asked);
        assert!(e.contains("65535 faulted samples of 200"), "{e}");
        let e = lied(
            |_, u| {
                if let Some(v) = u.first_mut() {
                    *v = 1e9;
                }
            },
            asked,
        );
        assert!(
            e.contains("an output of 1000000000 at sample 0, outside the loop's limits [-20, 100]"),
            "{e}"
        );
        // The baseline in place of gains the controller runs as they are.
        let e = lied(|d, _| d.explored = sim::PAPER_BASELINE, asked);
        assert!(e.contains("ran other gains than asked for"), "{e}");
        // An honest device's answers pass the same checks.
        let definition = definition();
        let mut link = DeviceRunner::connect(
            Box::new(InProcess::new(&definition)),
            &definition,
            0,
            quick(),
        )
        .unwrap();
        link.run_episode(asked).unwrap();
    }

    fn connect_error_for(definition: &LoopDefinition) -> String {
        DeviceRunner::connect(
            Box::new(Scripted(Vec::new(), false)),
            definition,
            0,
            quick(),
        )
        .unwrap_err()
        .to_string()
    }
}
