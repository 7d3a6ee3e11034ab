//! Byte links to a device that runs episodes (docs/WIRE.md): a TCP socket,
//! a serial port, or an emulated board that `pidtune` starts itself.

mod qemu;

pub use qemu::Qemu;

use crate::error::{Error, Result};
use std::io::{self, Read, Write};
use std::net::TcpStream;
use std::path::PathBuf;
use std::time::Duration;

/// A byte stream to the device.
pub trait Transport: Send {
    /// Writes all of `bytes`.
    ///
    /// # Errors
    /// The link is gone.
    fn send(&mut self, bytes: &[u8]) -> io::Result<()>;

    /// Reads what has arrived into `buffer`, waiting at most `timeout`;
    /// `Ok(0)` when nothing came in time.
    ///
    /// # Errors
    /// The link is gone (a closed socket is
    /// [`io::ErrorKind::UnexpectedEof`]).
    fn receive(&mut self, buffer: &mut [u8], timeout: Duration) -> io::Result<usize>;
}

impl Transport for TcpStream {
    fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.write_all(bytes)?;
        self.flush()
    }

    fn receive(&mut self, buffer: &mut [u8], timeout: Duration) -> io::Result<usize> {
        self.set_read_timeout(Some(timeout.max(Duration::from_millis(1))))?;
        match self.read(buffer) {
            Ok(0) => Err(io::Error::new(
                io::ErrorKind::UnexpectedEof,
                "the device closed the link",
            )),
            Ok(n) => Ok(n),
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                ) =>
            {
                Ok(0)
            }
            Err(e) => Err(e),
        }
    }
}

/// A serial port ([`serialport`]).
struct Serial(Box<dyn serialport::SerialPort>);

impl Transport for Serial {
    fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.0.write_all(bytes)?;
        self.0.flush()
    }

    fn receive(&mut self, buffer: &mut [u8], timeout: Duration) -> io::Result<usize> {
        self.0
            .set_timeout(timeout.max(Duration::from_millis(1)))
            .map_err(io::Error::other)?;
        match self.0.read(buffer) {
            Ok(n) => Ok(n),
            Err(e) if e.kind() == io::ErrorKind::TimedOut => Ok(0),
            Err(e) => Err(e),
        }
    }
}

/// Where episodes run: `--loop` on the command line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RunnerSpec {
    /// In the simulator (the default).
    Simulated,
    /// A device behind a TCP socket (a board's network bridge, QEMU's
    /// chardev, a test proxy).
    Tcp(String),
    /// A device on a serial port.
    Serial {
        /// The port.
        path: String,
        /// Its speed.
        baud: u32,
    },
    /// The Cortex-M4 image on QEMU's mps2-an386, started by `pidtune`.
    Qemu(PathBuf),
    /// In the simulator, on another loop file's `[plant]`: a stand-in for
    /// a process that is not the loop's model (a model-mismatch test).
    Plant(PathBuf),
}

/// The image `--loop qemu` starts when none is named, relative to the
/// repository's root (`cd tests/firmware && cargo build --release`).
pub const DEFAULT_IMAGE: &str =
    "tests/firmware/target/thumbv7em-none-eabihf/release/episode-server";

impl RunnerSpec {
    /// Parses `sim`, `tcp:HOST:PORT`, `serial:PATH[@BAUD]` (115 200 Bd by
    /// default), `qemu[:IMAGE]` or `plant:FILE`.
    ///
    /// ```
    /// use runners::link::RunnerSpec;
    /// assert_eq!(RunnerSpec::parse("tcp:127.0.0.1:4000")?, RunnerSpec::Tcp("127.0.0.1:4000".into()));
    /// assert_eq!(
    ///     RunnerSpec::parse("serial:/dev/ttyACM0@921600")?,
    ///     RunnerSpec::Serial { path: "/dev/ttyACM0".into(), baud: 921_600 }
    /// );
    /// assert_eq!(RunnerSpec::parse("plant:truth.toml")?, RunnerSpec::Plant("truth.toml".into()));
    /// assert!(RunnerSpec::parse("udp:1.2.3.4:5").is_err());
    /// # Ok::<(), runners::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::Invalid`] naming the accepted forms.
    pub fn parse(text: &str) -> Result<Self> {
        let invalid = || {
            Error::invalid(format!(
                "--loop '{text}': use sim, tcp:HOST:PORT, serial:PATH[@BAUD], qemu[:IMAGE] or plant:FILE"
            ))
        };
        let (kind, rest) = text.split_once(':').unwrap_or((text, ""));
        match kind {
            "sim" if rest.is_empty() => Ok(Self::Simulated),
            "qemu" if rest.is_empty() => Ok(Self::Qemu(PathBuf::from(DEFAULT_IMAGE))),
            "qemu" => Ok(Self::Qemu(PathBuf::from(rest))),
            "plant" if !rest.is_empty() => Ok(Self::Plant(PathBuf::from(rest))),
            "tcp"
                if rest
                    .rsplit_once(':')
                    .is_some_and(|(h, p)| !h.is_empty() && p.parse::<u16>().is_ok()) =>
            {
                Ok(Self::Tcp(rest.to_string()))
            }
            "serial" if !rest.is_empty() => {
                let (path, baud) = match rest.rsplit_once('@') {
                    Some((path, baud)) => (path, baud.parse().map_err(|_| invalid())?),
                    None => (rest, 115_200),
                };
                Ok(Self::Serial {
                    path: path.to_string(),
                    baud,
                })
            }
            _ => Err(invalid()),
        }
    }

    /// Whether the episodes run on a device over a link (not in the
    /// simulator).
    pub fn is_device(&self) -> bool {
        !matches!(self, Self::Simulated | Self::Plant(_))
    }

    /// The link's transport, opened.
    ///
    /// # Errors
    /// [`Error::Link`]: the device cannot be reached.
    pub fn open(&self) -> Result<Box<dyn Transport>> {
        match self {
            Self::Simulated | Self::Plant(_) => Err(Error::invalid("the simulator has no link")),
            Self::Tcp(address) => {
                let stream = TcpStream::connect(address)
                    .map_err(|e| Error::Link(format!("cannot connect to {address}: {e}")))?;
                stream
                    .set_nodelay(true)
                    .map_err(|e| Error::Link(format!("{address}: {e}")))?;
                Ok(Box::new(stream))
            }
            Self::Serial { path, baud } => {
                let port = serialport::new(path, *baud)
                    .open()
                    .map_err(|e| Error::Link(format!("cannot open {path}: {e}")))?;
                Ok(Box::new(Serial(port)))
            }
            Self::Qemu(image) => Ok(Box::new(Qemu::start(image)?)),
        }
    }
}

impl std::fmt::Display for RunnerSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Simulated => f.write_str("sim"),
            Self::Tcp(address) => write!(f, "tcp:{address}"),
            Self::Serial { path, baud } => write!(f, "serial:{path}@{baud}"),
            Self::Qemu(image) => write!(f, "qemu:{}", image.display()),
            Self::Plant(file) => write!(f, "plant:{}", file.display()),
        }
    }
}
