//! The CMSDK APB UART0 of the MPS2 AN386 board, which QEMU connects to its
//! first `-serial` chardev. Memory-mapped registers need volatile access,
//! hence the `unsafe` here and nowhere else in the image: there is no
//! peripheral-access crate for this board.

use core::convert::Infallible;
use core::ptr::{read_volatile, write_volatile};

const BASE: usize = 0x4000_4000;
const DATA: *mut u32 = BASE as *mut u32;
const STATE: *mut u32 = (BASE + 0x04) as *mut u32;
const CTRL: *mut u32 = (BASE + 0x08) as *mut u32;
const BAUDDIV: *mut u32 = (BASE + 0x10) as *mut u32;

const TX_FULL: u32 = 1 << 0;
const RX_FULL: u32 = 1 << 1;
const TX_ENABLE: u32 = 1 << 0;
const RX_ENABLE: u32 = 1 << 1;

/// UART0, transmitter and receiver enabled.
#[derive(Debug)]
pub struct Uart(());

impl Uart {
    /// Enables UART0 at 115 200 Bd from the board's 25 MHz clock (QEMU does
    /// not pace the bytes, but refuses a divider below 16).
    pub fn take() -> Self {
        // SAFETY: the UART0 registers are valid device memory on this
        // board; the image is single-threaded and no one else touches them.
        unsafe {
            write_volatile(BAUDDIV, 217);
            write_volatile(CTRL, TX_ENABLE | RX_ENABLE);
        }
        Self(())
    }

    /// The received byte, if one is waiting.
    pub fn read(&mut self) -> Option<u8> {
        // SAFETY: as in `take`.
        unsafe {
            if read_volatile(STATE) & RX_FULL == 0 {
                return None;
            }
            Some((read_volatile(DATA) & 0xff) as u8)
        }
    }

    fn write_byte(&mut self, byte: u8) {
        // SAFETY: as in `take`.
        unsafe {
            while read_volatile(STATE) & TX_FULL != 0 {}
            write_volatile(DATA, u32::from(byte));
        }
    }
}

impl embedded_io::ErrorType for Uart {
    type Error = Infallible;
}

impl embedded_io::Write for Uart {
    fn write(&mut self, bytes: &[u8]) -> Result<usize, Infallible> {
        for &byte in bytes {
            self.write_byte(byte);
        }
        Ok(bytes.len())
    }

    fn flush(&mut self) -> Result<(), Infallible> {
        Ok(())
    }
}
