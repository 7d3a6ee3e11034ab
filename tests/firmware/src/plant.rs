//! The paper's plant 0.3 e^(-10s)/(25s^2 + 10s + 1), discretised by exact ZOH at 1 s on the
//! host (`sim`), as f32 bit patterns. Generated: `PIDTUNE_REGENERATE=1 cargo test -p trainer
//! --test firmware`; that test fails if this file and `sim` disagree.

use sim::DiscretePlant;

const A: [[u32; 2]; 2] = [[0x3f7b839b, 0x3f519857], [0xbd06240f, 0x3f27ad12]];
const B: [u32; 2] = [0x3ee04baf, 0x3f519857];
const C: [u32; 2] = [0x3c449ba6, 0x00000000];
const DELAY: usize = 10;

/// The plant at rest.
pub fn paper() -> DiscretePlant<2, 16> {
    let f = f32::from_bits;
    let a = [[f(A[0][0]), f(A[0][1])], [f(A[1][0]), f(A[1][1])]];
    match DiscretePlant::new(a, B.map(f), C.map(f), DELAY) {
        Ok(plant) => plant,
        Err(_) => panic!("generated plant constants are finite"),
    }
}
