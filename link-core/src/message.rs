//! What the host and the device say to each other (docs/WIRE.md).

use heapless::Vec;
use pid_core::GainTableView;
use serde::{Deserialize, Serialize};
use supervisor_core::EpisodeRecord;

/// Samples of `y` and of `u` in one [`Response::Samples`] frame: 32 of each
/// keep a frame under [`crate::MAX_FRAME`] and a UART's burst short.
pub const CHUNK_SAMPLES: usize = 32;

/// Host → device.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Request<'a> {
    /// "Who are you?": answered with [`Response::Hello`].
    Hello,
    /// Run one episode, or resend it when `id` and everything else repeat.
    RunEpisode(#[serde(borrow)] RunEpisode<'a>),
    /// Run the relay (protocol 6; protocols 2 to 5 had another relay in
    /// this place, which the host ran on the device whole): a relay test,
    /// or of amplitude 0 a bump test.
    #[cfg(feature = "experiments")]
    RunRelay(#[serde(borrow)] crate::RunRelay<'a>),
    /// Holds the relay's place in an image without the experiments, so
    /// that later requests keep their numbers on the wire; never read.
    #[cfg(not(feature = "experiments"))]
    #[doc(hidden)]
    RunRelay(NotBuilt),
    /// Holds the place of protocols 2 to 5's bump test (a relay of
    /// amplitude 0 now), so that later requests keep their numbers; never
    /// read.
    #[doc(hidden)]
    RetiredBump(NotBuilt),
    /// Run the host's loop from now on, when it lies inside the device's
    /// [`crate::Envelope`] (protocol 3): answered with
    /// [`Response::Adoption`].
    Adopt(#[serde(borrow)] Adopt<'a>),
    /// [`Request::Adopt`] at an operating point (protocol 4): the loop's
    /// signals are deviations from `rest`, in the device's units. Answered
    /// with [`Response::Adoption`].
    AdoptAt(#[serde(borrow)] AdoptAt<'a>),
    /// [`Request::RunEpisode`] with a load step after the setpoint step
    /// (protocol 5): the host's `[objective] load`.
    #[cfg(feature = "load-step")]
    RunLoadEpisode(#[serde(borrow)] crate::RunLoadEpisode<'a>),
    /// Holds the load episode's place in an image without it; never read.
    #[cfg(not(feature = "load-step"))]
    #[doc(hidden)]
    RunLoadEpisode(NotBuilt),
}

/// A message this image was built without: it keeps its variant's place in
/// the enum and cannot be read (it has no values), so a device answers it
/// as a request it does not know.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum NotBuilt {}

/// The loop the host will tune, for the device to adopt.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Adopt<'a> {
    /// A one-entry gain table of the loop (its baseline's, as `tune`
    /// writes it): its header states the loop's settings and rule, checked
    /// exactly as an episode's table is.
    pub table: &'a [u8],
}

/// The loop the host will tune and the operating point its deviations are
/// measured from (protocol 4).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdoptAt<'a> {
    /// As [`Adopt::table`].
    pub table: &'a [u8],
    /// `[loop] rest`: the device runs the loop on `y − rest.y` and applies
    /// `rest.u + u`.
    pub rest: crate::OperatingPoint,
}

/// The answer to [`Request::Adopt`] and [`Request::AdoptAt`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Adoption {
    /// Whether the device runs the host's loop from now on (until it
    /// reboots, or adopts another).
    pub adopted: bool,
    /// The bound the loop breaks, when it lies outside the envelope.
    pub outside: Option<crate::Unadmitted>,
    /// The loops the device adopts; `None` for a device that runs only its
    /// own.
    pub envelope: Option<crate::Envelope>,
}

/// One episode to run: a step test from the process's start condition.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunEpisode<'a> {
    /// The host's number for this episode; a repeat with the same request
    /// is answered from the device's cache.
    pub id: u32,
    /// The step's setpoint.
    pub setpoint: f32,
    /// Whether the supervisor may switch (off only for the paper's
    /// unsupervised runs).
    pub supervised: bool,
    /// Bumpless switch to the baseline ([`supervisor_core::SupervisorConfig::with_bumpless_switch`]).
    pub bumpless_switch: bool,
    /// A one-entry gain table (docs/GAIN-TABLE.md) with the gains to run,
    /// checked exactly as a flashed table is.
    pub table: &'a [u8],
}

/// Device → host.
// One is built at a time, on the stack, and sent: boxing the large variant
// would need an allocator.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Response {
    /// The device's identity and loop, sent at boot and on request.
    Hello(Hello),
    /// `y` and `u` of samples `first ..`.
    Samples(SampleChunk),
    /// The episode's end: the supervisor's record.
    Done(EpisodeDone),
    /// A request that was not run, and why; the baseline stays in force.
    Refused(Refusal),
    /// A relay's end (protocol 6), after its samples.
    #[cfg(feature = "experiments")]
    ExperimentDone(crate::ExperimentDone),
    /// Holds the experiments' place in an image without them; never sent.
    #[cfg(not(feature = "experiments"))]
    #[doc(hidden)]
    ExperimentDone(NotBuilt),
    /// Whether the host's loop was adopted (protocol 3).
    Adoption(Adoption),
}

/// The device's identity and the loop it controls.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Hello {
    /// [`crate::PROTOCOL_VERSION`] of the firmware.
    pub protocol: u8,
    /// The firmware's build (the image's own number).
    pub build_id: u32,
    /// Boots of the device so far: a change tells the host that it reset.
    pub boot_count: u32,
    /// The longest episode it can hold.
    pub max_samples: u32,
    /// Whether each sample takes `Δt` of wall time (a real process), or runs
    /// as fast as the device computes (a stand-in model): how long the host
    /// waits for an episode.
    pub paced: bool,
    /// The loop it controls: every table it runs must be made for it.
    pub settings: LoopSettings,
}

/// A loop's fixed settings, as a gain table's header states them: a table
/// is run only when its header states exactly these.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LoopSettings {
    /// `Δt` (s).
    pub sample_time: f32,
    /// `u_min`, `u_max`.
    pub limits: [f32; 2],
    /// `Kp_min, Kp_max, τI_min, τI_max, τD_min, τD_max`.
    pub ranges: [f32; 6],
    /// `Kp0, τI0, τD0`.
    pub baseline: [f32; 3],
    /// `R_bmk`.
    pub benchmark_mse: f32,
    /// `λ`.
    pub lambda: f32,
    /// `T` (samples).
    pub episode_len: u32,
}

impl LoopSettings {
    /// The settings a table was made for.
    ///
    /// ```
    /// use link_core::LoopSettings;
    /// use pid_core::{GainTable, GainTableView, Gains, OutputLimits, ParamRanges,
    ///     SupervisorSettings, TableEntry};
    /// let gains = Gains::new(4.56, 8.85, 5.90)?;
    /// let ranges = ParamRanges::PAPER;
    /// let supervisor = SupervisorSettings { benchmark_mse: 15.0, lambda: 1.0, episode_len: 200 };
    /// let table = GainTable::<1>::new(1.0, OutputLimits::new(-20.0, 100.0)?, ranges, gains,
    ///     supervisor, &[TableEntry { schedule: 0.3, gains }])?;
    /// let mut bytes = [0u8; 92];
    /// let len = table.encode(&mut bytes)?;
    /// let settings = LoopSettings::of_table(&GainTableView::new(&bytes[..len])?);
    /// assert_eq!(settings.limits, [-20.0, 100.0]);
    /// assert_eq!(settings.episode_len, 200);
    /// # Ok::<(), Box<dyn core::error::Error>>(())
    /// ```
    pub fn of_table(table: &GainTableView<'_>) -> Self {
        let (ranges, baseline, supervisor) = (table.ranges(), table.baseline(), table.supervisor());
        let limits = table.limits();
        Self {
            sample_time: table.sample_time(),
            limits: [limits.min(), limits.max()],
            ranges: [
                ranges.kp.min,
                ranges.kp.max,
                ranges.ti.min,
                ranges.ti.max,
                ranges.td.min,
                ranges.td.max,
            ],
            baseline: [baseline.kp(), baseline.ti(), baseline.td()],
            benchmark_mse: supervisor.benchmark_mse,
            lambda: supervisor.lambda,
            episode_len: supervisor.episode_len,
        }
    }

    /// Whether `other` states the same loop, bit for bit (a `-0.0` limit is
    /// not a `0.0` one: the tables differ).
    pub fn same_as(&self, other: &Self) -> bool {
        // Written out: an iterator chain over the fields costs the episode
        // server 0.5 KB of flash at opt-level "s" (docs/BENCHMARKS.md).
        let bits = |s: &Self| {
            [
                s.sample_time.to_bits(),
                s.limits[0].to_bits(),
                s.limits[1].to_bits(),
                s.ranges[0].to_bits(),
                s.ranges[1].to_bits(),
                s.ranges[2].to_bits(),
                s.ranges[3].to_bits(),
                s.ranges[4].to_bits(),
                s.ranges[5].to_bits(),
                s.baseline[0].to_bits(),
                s.baseline[1].to_bits(),
                s.baseline[2].to_bits(),
                s.benchmark_mse.to_bits(),
                s.lambda.to_bits(),
                s.episode_len,
            ]
        };
        bits(self) == bits(other)
    }
}

/// `y` and `u` of the samples `first .. first + y.len()` of episode `id`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SampleChunk {
    /// The episode.
    pub id: u32,
    /// Index of the first sample.
    pub first: u32,
    /// Measurements.
    pub y: Vec<f32, CHUNK_SAMPLES>,
    /// Controller outputs.
    pub u: Vec<f32, CHUNK_SAMPLES>,
}

/// The end of episode `id`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeDone {
    /// The episode.
    pub id: u32,
    /// Whether it was answered from the cache (a repeated request).
    pub cached: bool,
    /// The gains it started with: the table's, or the baseline's when they
    /// overflow the discrete law.
    pub explored: [f32; 3],
    /// The supervisor's record as the core reported it. Postcard writes a
    /// nested struct's fields in place, so the wire bytes are those of the
    /// fields written flat (docs/WIRE.md lists them one by one).
    pub record: EpisodeRecord,
}

/// A request the device did not run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Refusal {
    /// The episode, when the frame was read far enough to know it.
    pub id: Option<u32>,
    /// Why.
    pub reason: Reason,
}

/// Why a frame or a request was refused (its code on the wire is its
/// position, from 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Reason {
    /// Not a COBS frame.
    Framing,
    /// The CRC-32 does not match.
    Checksum,
    /// Another protocol version.
    Version,
    /// The body is not a request.
    Malformed,
    /// Longer than [`crate::MAX_FRAME`].
    Oversized,
    /// The gain table fails its checks ([`pid_core::GainTableView::new`]).
    Table,
    /// The table was made for another loop ([`LoopSettings`]).
    Settings,
    /// The table has more than one entry.
    NotOneEntry,
    /// This image does not run the table's supervisor rule.
    Rule,
    /// The setpoint is not finite, or outside the device's
    /// [`crate::Envelope`].
    Setpoint,
    /// An experiment the device cannot run as asked (outputs outside its
    /// limits, an empty band, a budget too small), or one it does not run.
    Experiment,
    /// A load step that does not start inside the episode, is not finite,
    /// or weighs the errors after it by no finite positive weight
    /// (protocol 5).
    Load,
}
