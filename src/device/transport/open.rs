//! Opening a transport from a resource string: USB (USBTMC over nusb), TCP sockets, VXI-11,
//! HiSLIP and serial ports.
//!
//! A VXI-11 resource without a core port asks the portmapper on port 111, or on the port in
//! the environment variable [`PORTMAPPER_PORT_VARIABLE`] when it is set (a mock portmapper
//! needs no root that way). Mock and replay resources are not byte pipes this layer can make; they get their own
//! error variants so the connect layer above can recognise them (and should handle them first).

use super::Transport;
use super::hislip::{HislipOpenError, HislipTransport, message::HISLIP_PORT};
use super::serial::{SerialOpenError, SerialTransport};
use super::tcp::{TcpConnectError, TcpTransport};
use super::usbtmc::nusb_backend::{NusbBulk, UsbOpenError};
use super::usbtmc::{UsbBulk, UsbtmcTransport};
use super::vxi11::portmap::PORTMAP_PORT;
use super::vxi11::{CorePort, Vxi11OpenError, Vxi11Transport};
use crate::device::resource::Resource;
use std::io;
use std::path::PathBuf;
use std::time::Duration;

/// Why a resource could not be opened as a transport.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    #[error(
        "{resource} is a simulated instrument, opened by the mock layer rather than a transport"
    )]
    Mock { resource: String, name: String },
    #[error("{resource} is a recorded capture, served by replay rather than a transport")]
    Replay { resource: String, path: PathBuf },
    #[error(transparent)]
    Tcp(#[from] TcpConnectError),
    #[error(transparent)]
    Serial(#[from] SerialOpenError),
    #[error(transparent)]
    Vxi11(#[from] Vxi11OpenError),
    #[error(transparent)]
    Hislip(#[from] HislipOpenError),
    #[error("{PORTMAPPER_PORT_VARIABLE}=`{value}` is not a port number from 1 to 65535")]
    BadPortmapperPort { value: String },
    #[error(transparent)]
    Usb(#[from] UsbOpenError),
    /// The USB device opened but did not take the USBTMC clear at open.
    #[error("{resource}: the instrument did not accept the USBTMC clear at open: {source}")]
    UsbtmcSetup {
        resource: String,
        #[source]
        source: io::Error,
    },
}

/// Open the byte pipe `resource` names, with `timeout` for every later read and write (and
/// for connecting, where that can hang).
pub fn open(resource: &Resource, timeout: Duration) -> Result<Box<dyn Transport>, OpenError> {
    let name = resource.to_string();
    match resource {
        Resource::Tcp { host, port, .. } => {
            let transport = TcpTransport::connect(host, *port, timeout)?.renamed(name);
            Ok(Box::new(transport))
        }
        Resource::Vxi11 {
            host,
            core_port,
            device,
            ..
        } => {
            let core = match core_port {
                Some(port) => CorePort::Direct(*port),
                None => CorePort::Portmapper(portmapper_port()?),
            };
            let transport =
                Vxi11Transport::open(&name, &host.to_socket_host(), core, device, timeout)?;
            Ok(Box::new(transport))
        }
        Resource::Hislip {
            host,
            sub_address,
            port,
            ..
        } => {
            let transport = HislipTransport::open(
                &name,
                &host.to_socket_host(),
                port.unwrap_or(HISLIP_PORT),
                sub_address,
                timeout,
            )?;
            Ok(Box::new(transport))
        }
        Resource::Serial { port, settings } => {
            let transport =
                SerialTransport::open(port, settings.unwrap_or_default(), timeout)?.renamed(name);
            Ok(Box::new(transport))
        }
        Resource::Usb {
            vendor_id,
            product_id,
            serial,
            interface,
            ..
        } => {
            let bulk = open_usb(&name, *vendor_id, *product_id, serial, *interface)?;
            let transport =
                UsbtmcTransport::open(bulk, name.clone(), timeout).map_err(|source| {
                    OpenError::UsbtmcSetup {
                        resource: name,
                        source,
                    }
                })?;
            Ok(Box::new(transport))
        }
        Resource::Mock { name: mock } => Err(OpenError::Mock {
            resource: name,
            name: mock.clone(),
        }),
        Resource::Replay { path } => Err(OpenError::Replay {
            resource: name,
            path: path.clone(),
        }),
    }
}

/// The environment variable naming the portmapper's port for VXI-11 resources without a core
/// port (default 111).
pub const PORTMAPPER_PORT_VARIABLE: &str = "TPRF_VXI11_PORTMAPPER_PORT";

fn portmapper_port() -> Result<u16, OpenError> {
    match std::env::var(PORTMAPPER_PORT_VARIABLE) {
        Err(_) => Ok(PORTMAP_PORT),
        Ok(value) => match value.trim().parse::<u16>() {
            Ok(port) if port != 0 => Ok(port),
            _ => Err(OpenError::BadPortmapperPort { value }),
        },
    }
}

/// The nusb backend; with the `libusb` feature, libusb when nusb fails for a reason other
/// than the device being absent or forbidden.
fn open_usb(
    name: &str,
    vendor_id: u16,
    product_id: u16,
    serial: &str,
    interface: Option<u8>,
) -> Result<Box<dyn UsbBulk>, UsbOpenError> {
    match NusbBulk::open(name, vendor_id, product_id, serial, interface) {
        Ok(bulk) => Ok(Box::new(bulk)),
        #[cfg(feature = "libusb")]
        Err(
            nusb_error @ (UsbOpenError::Enumerate { .. }
            | UsbOpenError::Open { .. }
            | UsbOpenError::Busy { .. }),
        ) => {
            use super::usbtmc::rusb_backend::RusbBulk;
            match RusbBulk::open(name, vendor_id, product_id, serial, interface) {
                Ok(bulk) => {
                    eprintln!("tprf: nusb could not open the device ({nusb_error}); using libusb");
                    Ok(Box::new(bulk))
                }
                Err(_) => Err(nusb_error),
            }
        }
        Err(error) => Err(error),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::device::resource::parse;
    use std::io::{Read, Write};
    use std::net::{Ipv4Addr, TcpListener};

    fn open_text(text: &str) -> Result<Box<dyn Transport>, OpenError> {
        open(&parse(text).unwrap(), Duration::from_secs(2))
    }

    #[test]
    fn tcp_resource_opens_a_socket_named_as_written() {
        let listener = TcpListener::bind((Ipv4Addr::LOCALHOST, 0)).unwrap();
        let port = listener.local_addr().unwrap().port();
        let server = std::thread::spawn(move || {
            let (mut socket, _) = listener.accept().unwrap();
            let mut command = [0u8; 6];
            socket.read_exact(&mut command).unwrap();
            assert_eq!(&command, b"*IDN?\n");
            socket.write_all(b"TPRF,OPEN,0,1\n").unwrap();
        });
        let text = format!("TCPIP1::127.0.0.1::{port}::SOCKET");
        let mut link = open_text(&text).unwrap();
        assert_eq!(link.describe(), text);
        link.write_all(b"*IDN?\n").unwrap();
        let mut reply = [0u8; 14];
        link.read_exact(&mut reply).unwrap();
        assert_eq!(&reply, b"TPRF,OPEN,0,1\n");
        server.join().unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn serial_resource_opens_the_port_with_its_settings() {
        use serialport::SerialPort;
        let (mut instrument, terminal) = serialport::TTYPort::pair().unwrap();
        let path = terminal.name().unwrap();
        let text = format!("ASRL{path}::115200,8N1::INSTR");
        let mut link = open_text(&text).unwrap();
        drop(terminal);
        assert_eq!(link.describe(), text);
        instrument.set_timeout(Duration::from_secs(2)).unwrap();
        link.write_all(b"*IDN?\n").unwrap();
        let mut command = [0u8; 6];
        instrument.read_exact(&mut command).unwrap();
        assert_eq!(&command, b"*IDN?\n");
    }

    #[test]
    fn mock_and_replay_get_their_own_errors() {
        match open_text("mock::rigol-ds1000z") {
            Err(OpenError::Mock { name, .. }) => assert_eq!(name, "rigol-ds1000z"),
            Err(other) => panic!("wrong error: {other}"),
            Ok(_) => panic!("a mock opened as a transport"),
        }
        match open_text("replay::captures/plane") {
            Err(OpenError::Replay { path, .. }) => {
                assert_eq!(path, PathBuf::from("captures/plane"))
            }
            Err(other) => panic!("wrong error: {other}"),
            Ok(_) => panic!("a replay opened as a transport"),
        }
    }

    #[test]
    fn absent_usb_and_serial_devices_are_clear_errors() {
        let Err(err) = open_text("USB0::0x1AB1::0x04CE::ABSENT::INSTR") else {
            panic!("an absent USB device opened");
        };
        assert!(matches!(err, OpenError::Usb(_)), "{err:?}");
        let Err(err) = open_text("ASRL/dev/tprf-absent::INSTR") else {
            panic!("an absent serial port opened");
        };
        assert!(err.to_string().contains("no such serial port"), "{err}");
    }
}
