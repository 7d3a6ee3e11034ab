//! The harnesses on stable, without coverage guidance: every corpus input,
//! then `--execs` mutations of them drawn from `--seed` (bit flips,
//! interesting bytes and `f32` bit patterns, insertions, deletions,
//! splices). A failing input is written to `fuzz/artifacts/TARGET/` and the
//! run exits 1 (docs/FUZZING.md).
//!
//! `cargo run --release --manifest-path fuzz/Cargo.toml --bin replay -- \
//!     [--target NAME] [--execs N] [--seed S]`

use std::panic;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// SplitMix64: seeded, no dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const FLOATS: [f32; 12] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    f32::NAN,
    f32::INFINITY,
    f32::NEG_INFINITY,
    f32::MAX,
    f32::MIN,
    f32::MIN_POSITIVE,
    1e-45,
    1e38,
];
const BYTES: [u8; 6] = [0, 1, 0x7f, 0x80, 0xfe, 0xff];

fn mutate(input: &[u8], other: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut v = input.to_vec();
    for _ in 0..1 + rng.below(4) {
        let at = rng.below(v.len() + 1);
        match rng.below(7) {
            0 if !v.is_empty() => {
                let i = at.min(v.len() - 1);
                v[i] ^= 1 << rng.below(8);
            }
            1 if !v.is_empty() => {
                let i = at.min(v.len() - 1);
                v[i] = BYTES[rng.below(BYTES.len())];
            }
            2 if v.len() >= 4 => {
                let i = (at.min(v.len() - 4)) & !3;
                v[i..i + 4].copy_from_slice(&FLOATS[rng.below(FLOATS.len())].to_le_bytes());
            }
            3 => v.insert(at, rng.next() as u8),
            4 if !v.is_empty() => {
                let end = (at + 1 + rng.below(8)).min(v.len());
                v.drain(at.min(end)..end);
            }
            5 if !other.is_empty() => {
                let from = rng.below(other.len());
                let len = 1 + rng.below(other.len() - from);
                let chunk = other[from..from + len].to_vec();
                v.splice(at..at, chunk);
            }
            _ if !v.is_empty() => {
                let i = at.min(v.len() - 1);
                v[i] = v[i].wrapping_add(1 + rng.below(3) as u8);
            }
            _ => v.push(rng.next() as u8),
        }
    }
    v
}

fn corpus(dir: &Path) -> Vec<Vec<u8>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.sort();
    files.iter().filter_map(|f| std::fs::read(f).ok()).collect()
}

fn save(target: &str, input: &[u8]) -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("artifacts")
        .join(target);
    let _ = std::fs::create_dir_all(&dir);
    let hash = input.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
    });
    let path = dir.join(format!("crash-{hash:016x}"));
    let _ = std::fs::write(&path, input);
    path
}

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let only = arg(&args, "--target");
    let execs: u64 = arg(&args, "--execs").map_or(100_000, |v| v.parse().expect("--execs N"));
    let seed: u64 = arg(&args, "--seed").map_or(1, |v| v.parse().expect("--seed S"));
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus");
    // A failing harness reports through the exit code and the saved input.
    panic::set_hook(Box::new(|_| {}));
    let mut failed = false;
    for (name, harness) in pidtune_fuzz::TARGETS {
        if only.as_deref().is_some_and(|t| t != name) {
            continue;
        }
        let inputs = corpus(&root.join(name));
        assert!(!inputs.is_empty(), "no corpus for {name}");
        let mut rng = Rng(seed ^ name.len() as u64);
        let started = Instant::now();
        let mut ran = 0u64;
        let mut failure = None;
        for input in &inputs {
            ran += 1;
            if panic::catch_unwind(|| harness(input)).is_err() {
                failure = Some(input.clone());
                break;
            }
        }
        while failure.is_none() && ran < execs + inputs.len() as u64 {
            let a = &inputs[rng.below(inputs.len())];
            let b = &inputs[rng.below(inputs.len())];
            let input = mutate(a, b, &mut rng);
            ran += 1;
            if panic::catch_unwind(|| harness(&input)).is_err() {
                failure = Some(input);
            }
        }
        let secs = started.elapsed().as_secs_f64();
        match failure {
            None => println!(
                "{name}: {ran} executions ({} corpus inputs, seed {seed}) in {secs:.1} s, {:.0}/s, 0 failures",
                inputs.len(),
                ran as f64 / secs
            ),
            Some(input) => {
                failed = true;
                println!(
                    "{name}: FAILED after {ran} executions: {}",
                    save(name, &input).display()
                );
            }
        }
    }
    if failed {
        std::process::exit(1);
    }
}
