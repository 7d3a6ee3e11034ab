//! A lab heater as a device sees it: a block heated electrically, losing
//! heat by convection and by radiation, measured through a sensor that lags
//! and reads in steps of 0.32 °C with some noise.

use link_core::Process;
use pid_core::{
    GainTable, Gains, OutputLimits, ParamRange, ParamRanges, SupervisorSettings, TableEntry,
};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use rand_pcg::Pcg64Mcg;

/// Stefan–Boltzmann's constant (W m⁻² K⁻⁴).
const SIGMA: f64 = 5.670_374e-8;
/// 0 °C in kelvin.
const KELVIN: f64 = 273.15;

/// The heater's physics and its sensor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeaterSpec {
    /// Heat capacity `C` (J/K).
    pub heat_capacity: f64,
    /// Heater power at `u = 100 %` (W).
    pub max_power: f64,
    /// Convective loss coefficient `h` (W/K).
    pub convection: f64,
    /// Emissivity × radiating area `εA` (m²).
    pub emissive_area: f64,
    /// Ambient temperature (°C).
    pub ambient: f64,
    /// The sensor's first-order lag (s).
    pub sensor_lag: f64,
    /// The sensor's resolution (°C).
    pub quantum: f64,
    /// Standard deviation of the sensor's noise before quantisation (°C).
    pub noise_std: f64,
    /// The sample time `Δt` (s) the device is served at.
    pub sample_time: f64,
}

impl HeaterSpec {
    /// The heater of `heater.toml`: about 0.49 °C per % near 40 °C, a
    /// 245 s time constant, a 5 s sensor lag, 0.32 °C steps, σ 0.05 °C.
    pub const LAB: Self = Self {
        heat_capacity: 500.0,
        max_power: 100.0,
        convection: 2.0,
        emissive_area: 0.009,
        ambient: 20.0,
        sensor_lag: 5.0,
        quantum: 0.32,
        noise_std: 0.05,
        sample_time: 2.0,
    };

    /// The loops this heater adopts from a host (link-core's
    /// [`link_core::Envelope`]): its own sample time, outputs within 0–100 %
    /// of its power, setpoints up to 80 °C above ambient.
    pub fn envelope(&self) -> link_core::Envelope {
        link_core::Envelope {
            sample_time: self.sample_time as f32,
            limits: [0.0, 100.0],
            setpoints: [0.0, 80.0],
        }
    }

    /// The heater's own loop, as a one-entry gain table: what it runs
    /// from its first boot, before any host has it adopt another. A
    /// cautious PI (`Kp` 2 %/°C, `τI` 250 s, the block's own time constant)
    /// over its whole range, episodes as long as its buffer; a host's loop
    /// inside [`HeaterSpec::envelope`] replaces it over the link.
    ///
    /// # Panics
    /// A sample time the core refuses in `self` (not `LAB`'s).
    pub fn own_table(&self, episode_len: u32) -> Vec<u8> {
        let range = |min, max| ParamRange { min, max };
        let gains = Gains::new(2.0, 250.0, 0.0).expect("a valid PI");
        let table = GainTable::<1>::new(
            self.sample_time as f32,
            OutputLimits::new(0.0, 100.0).expect("valid limits"),
            ParamRanges {
                kp: range(0.0, 50.0),
                ti: range(0.0, 2000.0),
                td: range(0.0, 200.0),
            },
            gains,
            SupervisorSettings {
                // A 40 °C step that this PI takes about 600 s to follow,
                // over 1024 samples: its cost is near 150 °C²; far above it,
                // the supervisor switches.
                benchmark_mse: 600.0,
                lambda: 1.0,
                episode_len,
            },
            &[TableEntry {
                schedule: 0.0,
                gains,
            }],
        )
        .expect("a valid table");
        let mut bytes = vec![0; table.encoded_len()];
        table.encode(&mut bytes).expect("the table's own length");
        bytes
    }

    /// Heat lost at block temperature `t` (°C), in W.
    fn loss(&self, t: f64) -> f64 {
        let (tk, ak) = (t + KELVIN, self.ambient + KELVIN);
        self.convection * (t - self.ambient)
            + self.emissive_area * SIGMA * (tk.powi(4) - ak.powi(4))
    }

    /// The output `u` (%) that holds the block at `ambient + rise` °C.
    pub fn holding_output(&self, rise: f64) -> f64 {
        100.0 * self.loss(self.ambient + rise) / self.max_power
    }

    /// The small-signal plant at `ambient + rise` °C: static gain (°C per
    /// %), the block's time constant (s) and the sensor's lag (s) — a
    /// second-order lag `K/((τ₁s + 1)(τ₂s + 1))`. The radiation makes both
    /// fall as the block gets hotter.
    pub fn linearised(&self, rise: f64) -> (f64, f64, f64) {
        let tk = self.ambient + rise + KELVIN;
        let slope = self.convection + 4.0 * self.emissive_area * SIGMA * tk.powi(3);
        (
            self.max_power / 100.0 / slope,
            self.heat_capacity / slope,
            self.sensor_lag,
        )
    }
}

/// The heater, at rest at ambient temperature until driven.
#[derive(Clone, Debug)]
pub struct Heater {
    spec: HeaterSpec,
    /// The block's temperature (°C).
    block: f64,
    /// The sensor's temperature (°C).
    sensor: f64,
    /// The output applied since the last sample (%).
    output: f64,
    noise: Normal<f64>,
    rng: Pcg64Mcg,
    seed: u64,
    /// The reading reported as 0: ambient (deviations from rest, as a loop
    /// file has them), or 0 °C for a device that reports absolute °C.
    zero: f64,
    /// How far ambient rises at each start but the first (°C): a room
    /// warming through the day.
    drift: f64,
    /// Whether the heater has started a run since it was built.
    started: bool,
    /// Units of the reading per °C (1: °C; 10: tenths of a degree, as
    /// many sensors' registers hold it).
    scale: f64,
}

/// Integration steps per sample: explicit Euler at `Δt/20` is far inside
/// its stability limit for these time constants (`Δt/20 = 0.1 s` against
/// 5 s and 245 s).
const SUBSTEPS: u32 = 20;

impl Heater {
    /// A heater of `spec` whose sensor noise is seeded by `seed` (the same
    /// seed, the same episodes: a resumed run is the uninterrupted one).
    ///
    /// # Panics
    /// A negative or non-finite noise level in `spec`.
    pub fn new(spec: HeaterSpec, seed: u64) -> Self {
        Self {
            spec,
            block: spec.ambient,
            sensor: spec.ambient,
            output: 0.0,
            noise: Normal::new(0.0, spec.noise_std).expect("a finite noise level ≥ 0"),
            rng: Pcg64Mcg::seed_from_u64(seed),
            seed,
            zero: spec.ambient,
            drift: 0.0,
            started: false,
            scale: 1.0,
        }
    }

    /// The same heater reporting absolute °C rather than the deviation
    /// from rest, as most firmware does: `pidtune commission` writes the
    /// rest it measured into the loop file (`[loop] rest`), and the device
    /// runs the adopted loop on the deviation from it (protocol 4;
    /// docs/WIRE.md, "The operating point").
    #[must_use]
    pub fn reporting_absolute(mut self) -> Self {
        self.zero = 0.0;
        self
    }

    /// The same heater in a room whose air warms by `per_episode` °C at
    /// each start of a run (an episode, or an experiment) after the first,
    /// so that an episode no longer starts at the rest an earlier
    /// experiment measured.
    #[must_use]
    pub fn drifting(mut self, per_episode: f64) -> Self {
        self.drift = per_episode;
        self
    }

    /// The same heater reporting `per_degree` units per °C (10: tenths of a
    /// degree).
    #[must_use]
    pub fn reporting_in(mut self, per_degree: f64) -> Self {
        self.scale = per_degree;
        self
    }

    /// The loops it adopts ([`HeaterSpec::envelope`]) in the units it
    /// reports: setpoints up to 80 °C above ambient either way.
    pub fn envelope(&self) -> link_core::Envelope {
        let mut envelope = self.spec.envelope();
        let (offset, scale) = (self.spec.ambient - self.zero, self.scale);
        envelope.setpoints = envelope
            .setpoints
            .map(|s| ((f64::from(s) + offset) * scale) as f32);
        envelope
    }

    /// What the heater is.
    pub fn spec(&self) -> &HeaterSpec {
        &self.spec
    }

    /// The block's temperature now (°C), which the sensor only lags behind.
    pub fn block(&self) -> f64 {
        self.block
    }
}

impl Process for Heater {
    /// Back to ambient, at rest, and the noise from its seed again: every
    /// episode starts from the same state, as a bench heater left to cool
    /// would (an unpaced device does so at once).
    fn start_episode(&mut self) {
        if self.started {
            self.spec.ambient += self.drift;
        }
        self.started = true;
        self.block = self.spec.ambient;
        self.sensor = self.spec.ambient;
        self.output = 0.0;
        self.rng = Pcg64Mcg::seed_from_u64(self.seed);
    }

    /// The sensor's reading as a *deviation from rest* (ambient), in °C:
    /// what the loop file's units are. Quantised after the noise.
    fn measure(&mut self) -> f32 {
        let raw = self.sensor + self.noise.sample(&mut self.rng);
        let quantised = (raw / self.spec.quantum).round() * self.spec.quantum;
        ((quantised - self.zero) * self.scale) as f32
    }

    /// Holds `output` (%, clamped to 0–100) for one sample: the block's
    /// energy balance `C dT/dt = P·u/100 − h(T − Tₐ) − εAσ(T⁴ − Tₐ⁴)` and
    /// the sensor's lag, integrated in [`SUBSTEPS`] steps.
    fn actuate(&mut self, output: f32) {
        self.output = f64::from(output).clamp(0.0, 100.0);
        let spec = &self.spec;
        let h = spec.sample_time / f64::from(SUBSTEPS);
        for _ in 0..SUBSTEPS {
            let heating = spec.max_power * self.output / 100.0;
            let block = self.block + h * (heating - spec.loss(self.block)) / spec.heat_capacity;
            self.sensor += h * (self.block - self.sensor) / spec.sensor_lag;
            self.block = block;
        }
    }
}
