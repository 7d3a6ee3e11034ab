//! The paper's loop, and every number of it, in one place: its plant,
//! sample time, step test, limits, baseline, benchmark, ranges and grid.
//! Nothing outside this module (and the trainer's `paper` preset) holds a
//! paper constant; every other loop derives its settings from its own plant
//! (docs/LOOP.md).

use crate::StepTest;
#[cfg(feature = "std")]
use crate::{Benchmark, Case, Direction, LoopSetup, PlantModel, Sopdt, stability::GridSpec};
#[cfg(feature = "std")]
use pid_core::{
    GainTable, Gains, OutputLimits, ParamRanges, SupervisorSettings, TableEntry, TableError,
};

/// The paper's baseline PID `(Kp0, τI0, τD0)`.
pub const PAPER_BASELINE: [f32; 3] = [4.56, 8.85, 5.90];

/// The paper's `R_bmk`, also the MSE threshold of its stability heuristic.
pub const PAPER_BENCHMARK: f32 = 15.0;

/// The paper's sample time `Δt` (s).
pub const PAPER_SAMPLE_TIME: f64 = 1.0;

/// The paper's map grid step, on every axis.
pub const PAPER_GRID_STEP: f32 = 0.2;

impl StepTest {
    /// The paper's step test: `r = 7.5`, `T = 200`.
    pub const PAPER: Self = Self {
        setpoint: 7.5,
        samples: 200,
    };
}

/// The paper's tuning ranges: `Kp ∈ [0,10]`, `τI ∈ [0,15]`, `τD ∈ [0,10]`.
#[cfg(feature = "std")]
pub const PAPER_RANGES: ParamRanges = ParamRanges::PAPER;

/// The paper's baseline as [`Gains`].
#[cfg(feature = "std")]
pub fn paper_baseline() -> Gains {
    let [kp, ti, td] = PAPER_BASELINE;
    // The constants are finite and positive.
    Gains::new(kp, ti, td).unwrap_or_else(|_| unreachable!("constant baseline is valid"))
}

/// Output limits of the paper's cases: `[0, 100]` (Case 1), `[−20, 100]`
/// (Case 2).
#[cfg(feature = "std")]
pub fn paper_limits(case: Case) -> OutputLimits {
    let (min, max) = match case {
        Case::One => (0.0, 100.0),
        Case::Two => (-20.0, 100.0),
    };
    OutputLimits::new(min, max).unwrap_or_else(|_| unreachable!("constant limits are valid"))
}

#[cfg(feature = "std")]
impl PlantModel {
    /// The paper's plant: `0.3 e^(−10 s) / (25 s² + 10 s + 1)`, a double
    /// pole at `τ = 5 s`.
    ///
    /// ```
    /// use sim::PlantModel;
    /// assert_eq!(PlantModel::paper(), PlantModel::sopdt(0.3, 5.0, 5.0, 10.0)?);
    /// # Ok::<(), sim::ModelError>(())
    /// ```
    pub fn paper() -> Self {
        Self::rational(&[0.3], &[25.0, 10.0, 1.0], 10.0)
            .unwrap_or_else(|_| unreachable!("constant plant is valid"))
    }
}

#[cfg(feature = "std")]
impl Sopdt {
    /// The paper's plant: `K = 0.3`, `τ = 5`, `θ = 10`.
    pub const PAPER: Self = Self {
        gain: 0.3,
        tau: 5.0,
        dead_time: 10.0,
    };
}

#[cfg(feature = "std")]
impl GridSpec {
    /// The paper's grid: step 0.2 over its ranges.
    pub fn paper() -> Self {
        Self::uniform(PAPER_RANGES, PAPER_GRID_STEP)
    }
}

#[cfg(feature = "std")]
impl LoopSetup {
    /// The paper's loop for `case`: its plant, `Δt = 1 s`, `r = 7.5`,
    /// `T = 200`, the case's limits, its baseline, `R_bmk = 15`, `λ = 1`,
    /// supervisor on, no noise, no disturbance.
    pub fn paper(case: Case) -> Self {
        Self {
            model: PlantModel::paper(),
            sample_time: PAPER_SAMPLE_TIME,
            test: StepTest::PAPER,
            limits: paper_limits(case),
            direction: Direction::Direct,
            baseline: paper_baseline(),
            benchmark: Benchmark::Fixed(PAPER_BENCHMARK),
            lambda: 1.0,
            supervised: true,
            noise: None,
            disturbance: None,
            rule: crate::SwitchRule::Paper,
            bumpless_switch: false,
            model_set: Vec::new(),
            controller: pid_core::ControllerSettings::PLAIN,
            effort: None,
        }
    }
}

#[cfg(feature = "std")]
/// The gain-scheduled comparator of the paper's adaptivity experiment: IMC-MAC designs at `K = 0.3`
/// and `K = 0.6` (`[2.87, 12.92, 3.99]` and `[1.44, 12.92, 3.99]`),
/// interpolated linearly in the true `K` by the core's own [`GainTable`].
///
/// ```
/// let table = sim::gain_schedule(&sim::Sopdt::PAPER, sim::paper_limits(sim::Case::Two))?;
/// let g = table.gains_at(0.45)?;
/// assert!((g.kp() - (2.870 + 1.435) / 2.0).abs() < 1e-3);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// The designs fall outside the paper's ranges.
pub fn gain_schedule(plant: &Sopdt, limits: OutputLimits) -> Result<GainTable<2>, TableError> {
    let design = |gain: f64| -> Result<TableEntry, TableError> {
        let [kp, ti, td] = Sopdt { gain, ..*plant }.imc_mac();
        Ok(TableEntry {
            schedule: gain as f32,
            gains: Gains::new(kp as f32, ti as f32, td as f32)?,
        })
    };
    GainTable::new(
        1.0,
        limits,
        PAPER_RANGES,
        paper_baseline(),
        SupervisorSettings {
            benchmark_mse: PAPER_BENCHMARK,
            lambda: 1.0,
            episode_len: 200,
        },
        &[design(0.3)?, design(0.6)?],
    )
}
