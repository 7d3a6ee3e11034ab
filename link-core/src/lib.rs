//! The episode link (docs/WIRE.md): the frames a tuning host and a device
//! exchange, and the device's [`EpisodeServer`], `no_std` and
//! allocation-free.
//!
//! The host sends "run episode `id` with this one-entry gain table"; the
//! device checks the table exactly as it checks a flashed one, runs the
//! step test on its [`Process`] under the same [`supervisor_core::SupervisedPid`]
//! the simulator runs, and answers with every sample's `y` and `u` and the
//! supervisor's record. A repeated request is answered from a cache, so that
//! a host that lost an answer asks again without running the plant twice.
//!
//! ```
//! use link_core::{EpisodeServer, LoopSettings, Process, Request, Response, ServerConfig,
//!     FrameReader, decode, encode, MAX_FRAME};
//! use pid_core::{Gains, OutputLimits, PidConfig};
//! use supervisor_core::{PaperOnly, SupervisorConfig};
//!
//! struct Tank(f32);
//! impl Process for Tank {
//!     fn start_episode(&mut self) { self.0 = 0.0; }
//!     fn measure(&mut self) -> f32 { self.0 }
//!     fn actuate(&mut self, u: f32) { self.0 += 0.1 * (u - self.0); }
//! }
//!
//! let pid = PidConfig::new(OutputLimits::new(-20.0, 100.0)?, 1.0)?;
//! let supervisor = SupervisorConfig::new(Gains::new(0.5, 4.0, 0.0)?, 1.0, 1.0, 50)?;
//! let settings = LoopSettings { sample_time: 1.0, limits: [-20.0, 100.0],
//!     ranges: [0.0, 10.0, 0.0, 15.0, 0.0, 10.0], baseline: [0.5, 4.0, 0.0],
//!     benchmark_mse: 1.0, lambda: 1.0, episode_len: 50 };
//! let config = ServerConfig { pid: &pid, supervisor: &supervisor, settings,
//!     envelope: None, build_id: 7, boot_count: 1, idle_setpoint: 0.0, paced: false };
//! let mut server = EpisodeServer::<PaperOnly, 64>::new(config)?;
//!
//! // The host asks who it is.
//! let mut wire = [0u8; MAX_FRAME + 1];
//! let len = encode(&Request::Hello, &mut wire)?;
//! let mut sent = Vec::new();
//! for &byte in &wire[..len] {
//!     server.receive(byte, &mut Tank(0.0), &mut sent)?;
//! }
//! let mut reader = FrameReader::<MAX_FRAME>::default();
//! let (last, body) = sent.split_last().unwrap();
//! assert!(body.iter().all(|&b| reader.push(b).is_none()));
//! match reader.push(*last).map(|frame| decode::<Response>(frame?)) {
//!     Some(Ok(Response::Hello(hello))) => assert_eq!(hello.settings, settings),
//!     other => panic!("{other:?}"),
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![no_std]
#![deny(missing_docs)]
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::indexing_slicing,
        clippy::unreachable,
        clippy::todo,
        clippy::unimplemented,
        clippy::arithmetic_side_effects
    )
)]

mod envelope;
#[cfg(feature = "experiments")]
mod experiment;
#[cfg(feature = "experiments")]
mod experiment_run;
mod frame;
mod load_step;
mod message;
mod operating_point;
mod process;
mod server;

pub use envelope::{Envelope, Unadmitted};
#[cfg(feature = "experiments")]
pub use experiment::{ExperimentDone, ExperimentOutcome, RunRelay};
pub use frame::{
    FrameReader, MAX_FRAME, OLDEST_PROTOCOL_VERSION, PROTOCOL_VERSION, TooLong, decode,
    decode_versioned, encode, encode_as,
};
pub use load_step::{LoadStep, RunLoadEpisode};
pub use message::{
    Adopt, AdoptAt, Adoption, CHUNK_SAMPLES, EpisodeDone, Hello, LoopSettings, NotBuilt, Reason,
    Refusal, Request, Response, RunEpisode, SampleChunk,
};
pub use operating_point::OperatingPoint;
pub use process::Process;
pub use server::{EpisodeServer, Served, ServerConfig, ServerError};
