//! `--loop qemu`: the episode-server image on QEMU's mps2-an386, its UART0
//! on a TCP socket that `pidtune` listens on.

use super::Transport;
use crate::error::{Error, Result};
use std::io;
use std::net::{TcpListener, TcpStream};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Runs its arguments in the background until standard input closes, then
/// stops them.
const WATCHDOG: &str = "\"$@\" & board=$!; read -r _; kill -KILL $board 2>/dev/null; wait";

/// How long QEMU may take to start and connect.
const START_TIMEOUT: Duration = Duration::from_secs(20);

/// A running emulated board; stopped when dropped.
#[derive(Debug)]
pub struct Qemu {
    child: Child,
    stream: TcpStream,
}

impl Qemu {
    /// Starts `image` and waits for its UART to connect.
    ///
    /// # Errors
    /// [`Error::Invalid`] for no image (a wrong argument); [`Error::Link`]
    /// for no `qemu-system-arm` or no connection.
    pub fn start(image: &Path) -> Result<Self> {
        if !image.is_file() {
            return Err(Error::Invalid(format!(
                "no firmware image at {}: build it with `cd tests/firmware && cargo build --release`, \
                 or name one with --loop qemu:IMAGE",
                image.display()
            )));
        }
        let listener = TcpListener::bind("127.0.0.1:0")
            .map_err(|e| Error::Link(format!("cannot listen for QEMU's UART: {e}")))?;
        let port = listener
            .local_addr()
            .map_err(|e| Error::Link(e.to_string()))?
            .port();
        // QEMU runs under a shell that stops it when its standard input
        // closes: when this process ends, however it ends (`kill -9`
        // included), no emulated board is left running.
        let mut child = Command::new("sh")
            .args(["-c", WATCHDOG, "sh", "qemu-system-arm"])
            .args(["-cpu", "cortex-m4", "-machine", "mps2-an386"])
            .args(["-display", "none", "-monitor", "none"])
            .args(["-semihosting-config", "enable=on,target=native"])
            .arg("-serial")
            .arg(format!("tcp:127.0.0.1:{port}"))
            .arg("-kernel")
            .arg(image)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::inherit())
            .spawn()
            .map_err(|e| Error::Link(format!("cannot start qemu-system-arm: {e}")))?;
        listener
            .set_nonblocking(true)
            .map_err(|e| Error::Link(e.to_string()))?;
        let started = Instant::now();
        let stream = loop {
            match listener.accept() {
                Ok((stream, _)) => break stream,
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => {}
                Err(e) => return Err(Error::Link(format!("QEMU's UART: {e}"))),
            }
            if let Ok(Some(status)) = child.try_wait() {
                return Err(Error::Link(format!("qemu-system-arm exited ({status})")));
            }
            if started.elapsed() > START_TIMEOUT {
                drop(child.stdin.take());
                let _ = child.wait();
                return Err(Error::Link("QEMU did not connect its UART".into()));
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        stream
            .set_nonblocking(false)
            .and_then(|()| stream.set_nodelay(true))
            .map_err(|e| Error::Link(e.to_string()))?;
        Ok(Self { child, stream })
    }
}

impl Transport for Qemu {
    fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.stream.send(bytes)
    }

    fn receive(&mut self, buffer: &mut [u8], timeout: Duration) -> io::Result<usize> {
        self.stream.receive(buffer, timeout)
    }
}

impl Drop for Qemu {
    fn drop(&mut self) {
        // Closing the watchdog's input stops QEMU; the shell then exits.
        drop(self.child.stdin.take());
        let _ = self.child.wait();
    }
}
