//! Serial ports and pseudo-terminals.
//!
//! Ports are opened with the [`serialport`] crate, built without its default
//! `libudev` feature: that feature only enumerates USB ports with their
//! vendor metadata (and needs `libudev-dev` to build); opening a port by its
//! path (`/dev/ttyACM0`, `/dev/rfcomm0`, `/dev/pts/3`) needs none of it.
//!
//! The thesis board talks 115200 baud, 8 data bits, no parity, one stop bit,
//! no flow control ([`DEFAULT_BAUD`], 8N1). A pseudo-terminal pair ([`Pty`])
//! stands in for the device where no hardware is attached: the simulator
//! writes the firmware's lines to the master end, the live reader opens the
//! slave's path like any port.

use nix::fcntl::{FcntlArg, FdFlag, fcntl};
use serialport::{DataBits, FlowControl, Parity, SerialPort, StopBits, TTYPort};
use std::io::{self, Read, Write};
use std::os::fd::AsRawFd;
use std::time::Duration;

/// The firmware's baud rate (`Serial.begin(115200)`).
pub const DEFAULT_BAUD: u32 = 115_200;

/// Errors opening ports and pseudo-terminals.
#[derive(Debug, thiserror::Error)]
pub enum PortError {
    /// The port could not be opened.
    #[error("{path}: {source}")]
    Open {
        /// The port's path.
        path: String,
        /// Why.
        #[source]
        source: serialport::Error,
    },
    /// No pseudo-terminal pair could be made.
    #[error("cannot create a pseudo-terminal: {0}")]
    Pty(#[source] serialport::Error),
}

/// How to open a port.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PortSettings {
    /// Path of the device.
    pub path: String,
    /// Baud rate (8N1, no flow control).
    pub baud: u32,
    /// Longest a read waits for data before returning `TimedOut`.
    pub read_timeout: Duration,
}

impl PortSettings {
    /// 115200 8N1 with a 50 ms read timeout.
    pub fn new(path: impl Into<String>) -> PortSettings {
        PortSettings { path: path.into(), baud: DEFAULT_BAUD, read_timeout: Duration::from_millis(50) }
    }

    /// With another baud rate.
    pub fn with_baud(mut self, baud: u32) -> PortSettings {
        self.baud = baud;
        self
    }
}

/// Open a port: `baud` 8N1, no flow control.
pub fn open(settings: &PortSettings) -> Result<Box<dyn SerialPort>, PortError> {
    serialport::new(&settings.path, settings.baud)
        .data_bits(DataBits::Eight)
        .parity(Parity::None)
        .stop_bits(StopBits::One)
        .flow_control(FlowControl::None)
        .timeout(settings.read_timeout)
        .open()
        .map_err(|source| PortError::Open { path: settings.path.clone(), source })
}

/// A pseudo-terminal pair: write to it (the device side), open [`Pty::path`]
/// as a port (the host side). Dropping it hangs up the slave, as unplugging
/// a USB device does.
pub struct Pty {
    master: TTYPort,
    /// The slave end stays open here so that the line discipline keeps its
    /// raw settings and data written before the reader opens it is kept.
    _slave: TTYPort,
    path: String,
}

impl std::fmt::Debug for Pty {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pty").field("path", &self.path).finish_non_exhaustive()
    }
}

impl Pty {
    /// A new pair in raw mode.
    pub fn open() -> Result<Pty, PortError> {
        let (mut master, slave) = TTYPort::pair().map_err(PortError::Pty)?;
        // `pair` opens both ends without close-on-exec: a child process (the
        // reader under test, a shell) would inherit the master and keep the
        // "device" plugged in after this side hangs up.
        for fd in [master.as_raw_fd(), slave.as_raw_fd()] {
            fcntl(fd, FcntlArg::F_SETFD(FdFlag::FD_CLOEXEC))
                .map_err(|e| PortError::Pty(serialport::Error::from(e)))?;
        }
        let path = slave.name().ok_or_else(|| {
            PortError::Pty(serialport::Error::new(serialport::ErrorKind::Unknown, "slave has no name"))
        })?;
        master.set_timeout(Duration::from_millis(200)).map_err(PortError::Pty)?;
        Ok(Pty { master, _slave: slave, path })
    }

    /// Path of the slave end (`/dev/pts/N`).
    pub fn path(&self) -> &str {
        &self.path
    }

    /// Write everything, waiting while the reader is slow (a full pty buffer
    /// makes single writes time out; they are retried up to `patience`).
    pub fn write_all_patiently(&mut self, mut bytes: &[u8], patience: Duration) -> io::Result<()> {
        let start = std::time::Instant::now();
        while !bytes.is_empty() {
            match self.master.write(bytes) {
                Ok(0) => return Err(io::Error::new(io::ErrorKind::WriteZero, "pty accepted nothing")),
                Ok(n) => bytes = &bytes[n..],
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted
                    ) =>
                {
                    if start.elapsed() > patience {
                        return Err(e);
                    }
                }
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }
}

impl Write for Pty {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.master.write(buf)
    }

    /// Written bytes are in the kernel already; there is nothing to drain.
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl Read for Pty {
    /// What the host writes to the port (nothing, for the thesis firmware).
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        self.master.read(buf)
    }
}
