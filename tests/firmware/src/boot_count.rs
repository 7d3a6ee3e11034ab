//! Boots since power-on, kept in RAM that the start-up code does not
//! initialise (`.uninit`): a reset keeps it, a power cycle starts it again.

use core::mem::MaybeUninit;
use core::ptr::{read_volatile, write_volatile};

/// Marks the counter as written by this image rather than left by power-on.
const MAGIC: u32 = 0x424f_4f54;

#[unsafe(link_section = ".uninit.BOOT_COUNT")]
static mut BOOT_COUNT: MaybeUninit<[u32; 2]> = MaybeUninit::uninit();

/// Counts this boot and returns the count (1 after power-on).
pub fn next() -> u32 {
    let cell = (&raw mut BOOT_COUNT).cast::<[u32; 2]>();
    // SAFETY: called once, before anything else runs; the cell is this
    // module's own static. After power-on its bits are arbitrary but every
    // bit pattern is a valid `[u32; 2]`, and the magic word tells a count
    // this image wrote from them.
    unsafe {
        let [magic, count] = read_volatile(cell);
        let count = if magic == MAGIC {
            count.wrapping_add(1)
        } else {
            1
        };
        write_volatile(cell, [MAGIC, count]);
        count
    }
}
