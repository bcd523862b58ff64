//! A serial port (`ASRL/dev/ttyACM0::INSTR`, `ASRLCOM3::INSTR`) through `serialport`.
//!
//! A stream transport like TCP: reads return what has arrived, every read and write has a
//! timeout, and a port that goes away (a USB-serial adapter unplugged, the far end of a
//! pseudo-terminal closed) is an error naming the port, never a zero-length read to spin on.
//! Opening errors say what to do: a missing port names `tprf devices`, a permission error names
//! the `dialout` group, a busy port says another program holds it.

use super::Transport;
use crate::device::resource::{FlowControl, Parity, SerialSettings};
use std::io::{self, Read, Write};
use std::time::Duration;

/// Why a serial port could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum SerialOpenError {
    #[error(
        "{resource}: no such serial port (run `tprf devices` to list the ports this machine has)"
    )]
    NotFound { resource: String },
    #[error(
        "{resource}: permission denied; on Linux add yourself to the group that owns the port (usually `dialout`: `sudo usermod -aG dialout $USER`, then log in again)"
    )]
    PermissionDenied { resource: String },
    #[error("{resource}: the port is busy or gone (another program may hold it open): {detail}")]
    Busy { resource: String, detail: String },
    #[error("{resource}: the port refused the settings {settings}: {detail}")]
    Settings {
        resource: String,
        settings: SerialSettings,
        detail: String,
    },
    #[error("{resource}: cannot open the port: {detail}")]
    Other { resource: String, detail: String },
    #[error("the timeout must be longer than zero")]
    ZeroTimeout,
}

/// An open serial port.
pub struct SerialTransport {
    port: Box<dyn serialport::SerialPort>,
    timeout: Duration,
    name: String,
}

impl std::fmt::Debug for SerialTransport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SerialTransport")
            .field("name", &self.name)
            .field("timeout", &self.timeout)
            .finish_non_exhaustive()
    }
}

impl SerialTransport {
    /// Open `port` (a device path or a Windows port name) with `settings`.
    pub fn open(
        port: &str,
        settings: SerialSettings,
        timeout: Duration,
    ) -> Result<Self, SerialOpenError> {
        let resource = format!("ASRL{port}::INSTR");
        if timeout.is_zero() {
            return Err(SerialOpenError::ZeroTimeout);
        }
        let builder = serialport::new(port, settings.baud)
            .data_bits(match settings.data_bits {
                5 => serialport::DataBits::Five,
                6 => serialport::DataBits::Six,
                7 => serialport::DataBits::Seven,
                _ => serialport::DataBits::Eight,
            })
            .parity(match settings.parity {
                Parity::None => serialport::Parity::None,
                Parity::Even => serialport::Parity::Even,
                Parity::Odd => serialport::Parity::Odd,
            })
            .stop_bits(if settings.stop_bits == 2 {
                serialport::StopBits::Two
            } else {
                serialport::StopBits::One
            })
            .flow_control(match settings.flow {
                FlowControl::None => serialport::FlowControl::None,
                FlowControl::Hardware => serialport::FlowControl::Hardware,
                FlowControl::Software => serialport::FlowControl::Software,
            })
            .timeout(timeout);
        // The builder opens exclusively by default (TIOCEXCL on Unix): a second program
        // writing to the same instrument would interleave commands.
        let opened = builder.open();
        let port_handle = opened.map_err(|error| {
            let detail = error.description.clone();
            match error.kind() {
                serialport::ErrorKind::Io(io::ErrorKind::NotFound) => SerialOpenError::NotFound {
                    resource: resource.clone(),
                },
                serialport::ErrorKind::Io(io::ErrorKind::PermissionDenied) => {
                    SerialOpenError::PermissionDenied {
                        resource: resource.clone(),
                    }
                }
                serialport::ErrorKind::NoDevice => SerialOpenError::Busy {
                    resource: resource.clone(),
                    detail,
                },
                serialport::ErrorKind::InvalidInput => SerialOpenError::Settings {
                    resource: resource.clone(),
                    settings,
                    detail,
                },
                _ => SerialOpenError::Other {
                    resource: resource.clone(),
                    detail,
                },
            }
        })?;
        Ok(SerialTransport {
            port: port_handle,
            timeout,
            name: resource,
        })
    }

    /// Wrap a port opened elsewhere (a pseudo-terminal in a test).
    pub fn from_port(
        mut port: Box<dyn serialport::SerialPort>,
        name: impl Into<String>,
        timeout: Duration,
    ) -> io::Result<Self> {
        port.set_timeout(timeout)?;
        Ok(SerialTransport {
            port,
            timeout,
            name: name.into(),
        })
    }

    /// Name the connection as the user wrote it, for messages.
    pub fn renamed(mut self, name: impl Into<String>) -> Self {
        self.name = name.into();
        self
    }

    /// The port's current line settings as the driver reports them.
    pub fn baud_rate(&self) -> io::Result<u32> {
        Ok(self.port.baud_rate()?)
    }

    fn map_error(&self, error: io::Error, doing: &str) -> io::Error {
        match error.kind() {
            io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock => io::Error::new(
                io::ErrorKind::TimedOut,
                format!(
                    "{}: {doing} timed out after {} s",
                    self.name,
                    self.timeout.as_secs_f64()
                ),
            ),
            // A hang-up shows as POLLHUP (BrokenPipe) or EIO, depending on the side and system.
            io::ErrorKind::BrokenPipe | io::ErrorKind::Other => io::Error::new(
                io::ErrorKind::BrokenPipe,
                format!(
                    "{}: the port went away during {doing} (unplugged, or the device closed it): {error}",
                    self.name
                ),
            ),
            _ => io::Error::new(error.kind(), format!("{}: {doing}: {error}", self.name)),
        }
    }
}

impl Read for SerialTransport {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if buf.is_empty() {
            return Ok(0);
        }
        match self.port.read(buf) {
            Ok(0) => Err(io::Error::new(
                io::ErrorKind::UnexpectedEof,
                format!("{}: the port closed", self.name),
            )),
            Ok(n) => Ok(n),
            Err(error) => Err(self.map_error(error, "read")),
        }
    }
}

impl Write for SerialTransport {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.port
            .write(buf)
            .map_err(|error| self.map_error(error, "write"))
    }
    fn flush(&mut self) -> io::Result<()> {
        self.port
            .flush()
            .map_err(|error| self.map_error(error, "flush"))
    }
}

impl Transport for SerialTransport {
    fn lines_may_share_a_write(&self) -> bool {
        true
    }
    fn set_timeout(&mut self, timeout: Duration) -> io::Result<()> {
        if timeout.is_zero() {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "the timeout must be longer than zero",
            ));
        }
        self.port.set_timeout(timeout)?;
        self.timeout = timeout;
        Ok(())
    }

    fn timeout(&self) -> Duration {
        self.timeout
    }

    /// Discard both directions' buffers: the tail of a reply that came too late, and
    /// commands not yet sent.
    fn clear(&mut self) -> io::Result<()> {
        self.port
            .clear(serialport::ClearBuffer::All)
            .map_err(io::Error::from)
    }

    fn describe(&self) -> String {
        self.name.clone()
    }
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;
    use serialport::{SerialPort, TTYPort};
    use std::thread;
    use std::time::Instant;

    /// A pseudo-terminal pair: the host opens the terminal side by its path, exactly as it
    /// would open /dev/ttyACM0; the test plays the instrument on the controlling side.
    fn pty_instrument(settings: SerialSettings) -> (SerialTransport, TTYPort) {
        let (mut instrument, terminal) = TTYPort::pair().expect("a pseudo-terminal pair");
        let path = terminal.name().expect("the terminal side has a path");
        let host = SerialTransport::open(&path, settings, Duration::from_secs(5))
            .expect("open the terminal side by path");
        drop(terminal);
        instrument
            .set_timeout(Duration::from_secs(5))
            .expect("instrument timeout");
        (host, instrument)
    }

    fn read_until_newline(source: &mut impl Read) -> io::Result<Vec<u8>> {
        let mut line = Vec::new();
        let mut byte = [0u8; 1];
        while !line.ends_with(b"\n") {
            source.read_exact(&mut byte)?;
            line.push(byte[0]);
        }
        Ok(line)
    }

    #[test]
    fn queries_an_instrument_behind_a_pseudo_terminal() {
        let (mut host, mut instrument) = pty_instrument(SerialSettings {
            baud: 115_200,
            ..SerialSettings::default()
        });
        assert_eq!(host.baud_rate().unwrap(), 115_200);
        let device = thread::spawn(move || {
            let command = read_until_newline(&mut instrument).unwrap();
            assert_eq!(command, b"*IDN?\n");
            // A binary reply: every byte value must pass unchanged through a raw port.
            let mut reply = b"#3256".to_vec();
            reply.extend(0..=255u8);
            reply.push(b'\n');
            instrument.write_all(&reply).unwrap();
            instrument
        });
        host.write_all(b"*IDN?\n").unwrap();
        host.flush().unwrap();
        let mut reply = vec![0u8; 5 + 256 + 1];
        host.read_exact(&mut reply).unwrap();
        assert_eq!(&reply[..5], b"#3256");
        assert!(reply[5..261].iter().copied().eq(0..=255u8));
        device.join().unwrap();
    }

    #[test]
    fn silent_port_times_out() {
        let (mut host, _instrument) = pty_instrument(SerialSettings::default());
        host.set_timeout(Duration::from_millis(30)).unwrap();
        let started = Instant::now();
        let err = host.read(&mut [0u8; 8]).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::TimedOut);
        assert!(
            err.to_string().contains("read timed out after 0.03 s"),
            "{err}"
        );
        assert!(started.elapsed() < Duration::from_secs(5));
    }

    #[test]
    fn far_end_closing_is_an_error_naming_the_port() {
        let (mut host, instrument) = pty_instrument(SerialSettings::default());
        drop(instrument);
        let err = host.read(&mut [0u8; 8]).unwrap_err();
        assert_ne!(err.kind(), io::ErrorKind::TimedOut, "{err}");
        assert!(err.to_string().contains("ASRL/dev/"), "{err}");
    }

    #[test]
    fn clear_discards_pending_input() {
        let (mut host, mut instrument) = pty_instrument(SerialSettings::default());
        instrument.write_all(b"stale reply\n").unwrap();
        instrument.flush().unwrap();
        // The bytes must have crossed before the clear for the clear to discard them.
        let deadline = Instant::now() + Duration::from_secs(5);
        while host.port.bytes_to_read().unwrap_or(0) < 12 && Instant::now() < deadline {
            thread::sleep(Duration::from_millis(1));
        }
        host.clear().unwrap();
        instrument.write_all(b"fresh\n").unwrap();
        assert_eq!(read_until_newline(&mut host).unwrap(), b"fresh\n");
    }

    #[test]
    fn missing_port_points_at_tprf_devices() {
        let err = SerialTransport::open(
            "/dev/tprf-no-such-port",
            SerialSettings::default(),
            Duration::from_secs(1),
        )
        .unwrap_err();
        assert!(matches!(err, SerialOpenError::NotFound { .. }), "{err:?}");
        assert!(err.to_string().contains("tprf devices"), "{err}");
    }
}
