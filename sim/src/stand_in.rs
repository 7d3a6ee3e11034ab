//! A plant as the device's process: the stand-in a firmware image steps
//! when it has no real process (feature `link`).

use crate::Plant;

/// `plant` as a [`link_core::Process`]: each episode starts from rest, and
/// a sample's measurement is taken exactly as [`crate::run_step_test`]
/// takes it, so that an episode served over the link is the simulator's
/// bit for bit.
///
/// ```
/// use link_core::Process;
/// use sim::{DiscretePlant, StandIn};
/// let mut process = StandIn(DiscretePlant::<1, 4>::new([[0.5]], [0.5], [1.0], 0)?);
/// process.actuate(2.0);
/// assert_eq!(process.measure(), 1.0);
/// process.start_episode();
/// assert_eq!(process.measure(), 0.0);
/// # Ok::<(), Box<dyn core::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct StandIn<P>(pub P);

impl<P: Plant> link_core::Process for StandIn<P> {
    fn start_episode(&mut self) {
        self.0.reset();
    }

    fn measure(&mut self) -> f32 {
        // `run_step_test` adds its measurement noise, zero without noise:
        // the same addition keeps the same bits (a −0 output becomes +0).
        self.0.output() + 0.0
    }

    fn actuate(&mut self, output: f32) {
        self.0.step(output);
    }
}
