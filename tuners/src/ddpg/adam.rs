//! Adam on a flat parameter vector.

use super::kernels::{self, AdamRates};

/// Adam's moment estimates for one parameter vector.
#[derive(Clone, Debug)]
pub struct Adam {
    learning_rate: f32,
    first: Vec<f32>,
    second: Vec<f32>,
    steps: i32,
}

impl Adam {
    const BETA1: f32 = 0.9;
    const BETA2: f32 = 0.999;
    const EPSILON: f32 = 1e-8;

    /// Zero moments for `len` parameters.
    pub fn new(len: usize, learning_rate: f32) -> Self {
        Self {
            learning_rate,
            first: vec![0.0; len],
            second: vec![0.0; len],
            steps: 0,
        }
    }

    /// One descent step along `grads`, with bias correction.
    pub fn step(&mut self, params: &mut [f32], grads: &[f32]) {
        self.steps = self.steps.saturating_add(1);
        kernels::adam_step(
            params,
            grads,
            (&mut self.first, &mut self.second),
            AdamRates {
                learning_rate: self.learning_rate,
                betas: (Self::BETA1, Self::BETA2),
                corrections: (
                    1.0 - Self::BETA1.powi(self.steps),
                    1.0 - Self::BETA2.powi(self.steps),
                ),
                epsilon: Self::EPSILON,
            },
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimises_a_quadratic() {
        let mut x = vec![3.0, -2.0];
        let mut adam = Adam::new(2, 0.05);
        for _ in 0..2000 {
            let grads = [2.0 * (x[0] - 1.0), 2.0 * (x[1] + 0.5)];
            adam.step(&mut x, &grads);
        }
        assert!(
            (x[0] - 1.0).abs() < 1e-3 && (x[1] + 0.5).abs() < 1e-3,
            "{x:?}"
        );
    }
}
