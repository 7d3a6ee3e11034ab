use trainer::config::TrainConfig;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let preset = args.get(1).map(|s| s.as_str()).unwrap_or("default");
    let seeds: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(3);
    for seed in 1..=seeds {
        let mut c = TrainConfig::preset(preset, sim::Case::Two).unwrap();
        c.seed = seed;
        if let Some(v) = args.get(3) {
            c.agent.actor_lr = v.parse().unwrap();
        }
        if let Some(v) = args.get(4) {
            c.agent.critic_lr = v.parse().unwrap();
        }
        if let Some(v) = args.get(5) {
            c.agent.updates_per_episode = v.parse().unwrap();
        }
        if let Some(v) = args.get(6) {
            c.agent.noise_decay = v.parse().unwrap();
        }
        if let Some(v) = args.get(7) {
            if v == "log" {
                c.reward = trainer::config::RewardScale::LogMseOverBaseline;
            }
        }
        if let Some(v) = args.get(8) {
            c.agent.batch = v.parse().unwrap();
        }
        let t = trainer::tuner::train(&c, |_| {}).unwrap();
        let sw = t.rows.iter().filter(|r| r.switched).count();
        let minr = t.rows.iter().map(|r| r.mse).fold(0.0f32, f32::max);
        println!(
            "seed {seed}: final {:?} mse {:.4} (gap {:.2}%) best {:.4} switches {sw} maxmse {minr:.2} wall {:.3}s unstable h{} e{}",
            t.final_gains,
            t.final_mse,
            100.0 * (t.final_mse / 4.5679 - 1.0),
            t.best.1,
            t.wall_s,
            t.implemented_unstable_heuristic,
            t.implemented_unstable_exact
        );
    }
}
