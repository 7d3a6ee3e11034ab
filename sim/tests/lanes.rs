//! The SIMD batches of the stability map against one episode at a time:
//! the same bits, lane by lane.

use pid_core::Gains;
use sim::stability::GridSpec;
use sim::{Case, F32x8, LoadDisturbance, LoopSetup, Noise, Simulator};

fn assert_lanes_match(sim: &mut Simulator, points: &[Gains]) {
    for chunk in points.chunks(8) {
        let lanes = sim.unsupervised_lanes::<F32x8>(chunk).expect("batches");
        assert_eq!(lanes.len(), chunk.len());
        for (&gains, lane) in chunk.iter().zip(lanes) {
            let one = sim.unsupervised_outcome(gains);
            assert_eq!(
                (lane.mse.to_bits(), lane.peak.to_bits()),
                (one.mse().to_bits(), one.peak.to_bits()),
                "{gains:?}"
            );
        }
    }
}

#[test]
fn case_one_grid_batches_give_the_scalar_bits() {
    let mut sim = Simulator::new(LoopSetup::paper(Case::One)).unwrap();
    assert_lanes_match(&mut sim, &GridSpec::paper().points(Case::One));
}

#[test]
fn case_two_grid_batches_give_the_scalar_bits() {
    let mut sim = Simulator::new(LoopSetup::paper(Case::Two)).unwrap();
    let points = GridSpec::paper().points(Case::Two);
    assert_eq!(points.len(), 195_075);
    assert_lanes_match(&mut sim, &points);
}

#[test]
fn a_load_disturbance_batches_too() {
    let mut setup = LoopSetup::paper(Case::Two);
    // The load part's squared errors weighed as an `[objective]` episode's.
    setup.disturbance = Some(LoadDisturbance {
        start: 120,
        magnitude: -5.0,
        weight: 3.7,
    });
    let mut sim = Simulator::new(setup).unwrap();
    let points: Vec<Gains> = GridSpec::paper()
        .points(Case::Two)
        .into_iter()
        .step_by(1009)
        .collect();
    assert_lanes_match(&mut sim, &points);
}

#[test]
fn noise_and_overflowing_gains_do_not_batch() {
    let mut setup = LoopSetup::paper(Case::Two);
    setup.noise = Some(Noise {
        std_dev: 0.1,
        seed: 1,
    });
    let noisy = Simulator::new(setup).unwrap();
    let gains = sim::paper_baseline();
    assert!(noisy.unsupervised_lanes::<F32x8>(&[gains]).is_none());

    let sim = Simulator::new(LoopSetup::paper(Case::Two)).unwrap();
    let overflowing = Gains::new(1e30, 1e-30, 0.0).unwrap();
    assert!(
        sim.unsupervised_lanes::<F32x8>(&[gains, overflowing])
            .is_none()
    );
    assert!(sim.unsupervised_lanes::<F32x8>(&[gains; 9]).is_none());
    assert!(sim.unsupervised_lanes::<F32x8>(&[]).is_none());
}
