//! The replay buffer: a ring of the last `capacity` transitions.

use rand::{Rng, RngExt};

/// `(s_k, a_k, r_k, s_{k+1})` of one episode.
#[derive(Clone, Debug, PartialEq)]
pub struct Transition {
    /// State before the episode (the previous episode's trajectories).
    pub state: Vec<f32>,
    /// Action in the actor's `[−1, 1]` space.
    pub action: Vec<f32>,
    /// Reward of the episode.
    pub reward: f32,
    /// State the episode produced.
    pub next_state: Vec<f32>,
}

/// Fixed-capacity ring; the oldest transition is overwritten first.
#[derive(Clone, Debug)]
pub struct ReplayBuffer {
    items: Vec<Transition>,
    capacity: usize,
    next: usize,
}

impl ReplayBuffer {
    /// An empty buffer for `capacity ≥ 1` transitions.
    pub fn new(capacity: usize) -> Self {
        Self {
            items: Vec::with_capacity(capacity),
            capacity: capacity.max(1),
            next: 0,
        }
    }

    /// Stores a transition.
    pub fn push(&mut self, t: Transition) {
        if self.items.len() < self.capacity {
            self.items.push(t);
        } else {
            self.items[self.next] = t;
        }
        self.next = (self.next + 1) % self.capacity;
    }

    /// Whether nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// `n` transitions drawn uniformly with replacement.
    pub fn sample<'a>(&'a self, n: usize, rng: &mut impl Rng) -> Vec<&'a Transition> {
        (0..n)
            .map(|_| &self.items[rng.random_range(0..self.items.len())])
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(reward: f32) -> Transition {
        Transition {
            state: vec![],
            action: vec![],
            reward,
            next_state: vec![],
        }
    }

    #[test]
    fn ring_keeps_the_newest() {
        let mut b = ReplayBuffer::new(3);
        for r in 0..5i16 {
            b.push(t(f32::from(r)));
        }
        let mut rewards: Vec<f32> = b.items.iter().map(|t| t.reward).collect();
        rewards.sort_by(f32::total_cmp);
        assert_eq!(rewards, [2.0, 3.0, 4.0]);
    }
}
