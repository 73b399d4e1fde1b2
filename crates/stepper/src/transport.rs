//! The byte link to a controller: a small trait, and its implementation on a serial port
//! (`serialport`, no default features). `stepper` reaches a controller only through a
//! [`Transport`].

use std::io::{self, Read, Write};
use std::time::Duration;

/// Why a transport operation failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TransportError {
    /// Nothing arrived (or could be written) within the timeout.
    #[error("timed out")]
    TimedOut,
    /// The other end is gone: `Ok(0)` from a read, a broken pipe or hang-up, or EIO/ENXIO as a
    /// pseudo-terminal or USB adapter reports an unplugged peer.
    #[error("disconnected: {detail}")]
    Disconnected {
        /// What the OS said.
        detail: String,
    },
    /// Any other I/O error.
    #[error("serial I/O error: {0}")]
    Io(#[source] io::Error),
    /// Opening or configuring the port failed.
    #[error("cannot open serial port {path}: {source}")]
    Open {
        /// Port path.
        path: String,
        /// The error from `serialport`.
        #[source]
        source: serialport::Error,
    },
}

/// A byte link with timeouts.
pub trait Transport {
    /// Writes all of `bytes`.
    fn send(&mut self, bytes: &[u8]) -> Result<(), TransportError>;
    /// Reads what is available into `buf`, waiting at most `timeout` for the first byte; returns
    /// the number of bytes (> 0) or [`TransportError::TimedOut`].
    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, TransportError>;
}

fn classify(e: io::Error) -> TransportError {
    use io::ErrorKind as K;
    match e.kind() {
        K::TimedOut | K::WouldBlock => TransportError::TimedOut,
        K::BrokenPipe
        | K::ConnectionReset
        | K::ConnectionAborted
        | K::NotConnected
        | K::UnexpectedEof
        | K::WriteZero => TransportError::Disconnected {
            detail: e.to_string(),
        },
        // EIO (5) and ENXIO (6): what Linux returns on a pty whose other side closed and on an
        // unplugged USB serial adapter.
        _ if matches!(e.raw_os_error(), Some(5) | Some(6)) => TransportError::Disconnected {
            detail: e.to_string(),
        },
        // serialport converts errno values to messages without the number: EIO is "I/O error"
        // (also what its poll wrapper reports for POLLERR), ENXIO "No such device or address".
        K::Other | K::NotFound
            if {
                let m = e.to_string();
                m.contains("I/O error") || m.contains("No such device")
            } =>
        {
            TransportError::Disconnected {
                detail: e.to_string(),
            }
        }
        _ => TransportError::Io(e),
    }
}

/// A [`Transport`] on a serial port (a real UART, a USB adapter or a pseudo-terminal).
pub struct SerialTransport {
    port: Box<dyn serialport::SerialPort>,
    timeout: Duration,
}

impl std::fmt::Debug for SerialTransport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SerialTransport")
            .field("port", &self.port.name())
            .finish()
    }
}

impl SerialTransport {
    /// Opens `path` at `baud` (8N1, no flow control).
    pub fn open(path: &str, baud: u32) -> Result<Self, TransportError> {
        let port = serialport::new(path, baud)
            .timeout(Duration::from_millis(10))
            .open()
            .map_err(|source| TransportError::Open {
                path: path.to_string(),
                source,
            })?;
        Ok(Self::from_port(port))
    }

    /// Wraps an open port (e.g. the master side of `TTYPort::pair()`).
    pub fn from_port(port: Box<dyn serialport::SerialPort>) -> Self {
        Self {
            port,
            timeout: Duration::ZERO,
        }
    }

    /// The port's name, if it has one.
    pub fn name(&self) -> Option<String> {
        self.port.name()
    }

    fn set_timeout(&mut self, timeout: Duration) -> Result<(), TransportError> {
        if timeout != self.timeout {
            self.port
                .set_timeout(timeout)
                .map_err(|e| TransportError::Io(e.into()))?;
            self.timeout = timeout;
        }
        Ok(())
    }
}

/// Write timeout: a frame is at most 80 bytes; at 9600 baud that is 83 ms.
const WRITE_TIMEOUT: Duration = Duration::from_millis(200);

impl Transport for SerialTransport {
    fn send(&mut self, bytes: &[u8]) -> Result<(), TransportError> {
        self.set_timeout(WRITE_TIMEOUT)?;
        let mut rest = bytes;
        while !rest.is_empty() {
            match self.port.write(rest) {
                Ok(0) => {
                    return Err(TransportError::Disconnected {
                        detail: "write returned 0".into(),
                    });
                }
                Ok(n) => rest = &rest[n..],
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(classify(e)),
            }
        }
        Ok(())
    }

    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, TransportError> {
        // serialport treats a zero timeout as "wait forever" on some platforms; use 1 us instead.
        self.set_timeout(timeout.max(Duration::from_micros(1)))?;
        loop {
            match self.port.read(buf) {
                Ok(0) => {
                    return Err(TransportError::Disconnected {
                        detail: "read returned 0 (end of file)".into(),
                    });
                }
                Ok(n) => return Ok(n),
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(classify(e)),
            }
        }
    }
}
