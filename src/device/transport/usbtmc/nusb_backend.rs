//! The real USB backend for USBTMC, on `nusb` (pure Rust, no libusb): finding an instrument
//! by vendor id, product id and serial number, claiming its USBTMC interface (class 0xFE,
//! subclass 0x03), and the bulk and control transfers [`UsbBulk`] asks for. Also the listing
//! `tprf devices` prints.
//!
//! On Linux the kernel's `usbtmc` driver binds test instruments as soon as they are plugged
//! in; to talk to the device directly the backend detaches it and says so on stderr.
//! Permission errors become a message with the exact udev rule for the instrument's vendor.

use super::{Endpoints, UsbBulk};
use crate::device::transport::usbtmc::control::{
    ControlRequest, TYPE_CLASS_ENDPOINT_IN, TYPE_CLASS_INTERFACE_IN,
};
use nusb::MaybeFuture;
use nusb::transfer::{Buffer, Bulk, ControlIn, ControlType, In, Out, Recipient, TransferError};
use std::io;
use std::time::Duration;

/// Interface class and subclass of USBTMC (application-specific class, test and measurement).
pub const USBTMC_CLASS: u8 = 0xFE;
pub const USBTMC_SUBCLASS: u8 = 0x03;

/// Oscilloscope makers whose vendor ids `tprf devices` recognises even when the USBTMC
/// interface cannot be read.
pub const KNOWN_VENDORS: &[(u16, &str)] = &[
    (0x1AB1, "Rigol"),
    (0xF4EC, "Siglent"),
    (0xF4ED, "Siglent"),
    (0x0957, "Keysight (Agilent)"),
    (0x2A8D, "Keysight"),
    (0x0699, "Tektronix"),
];

pub fn known_vendor(vendor_id: u16) -> Option<&'static str> {
    KNOWN_VENDORS
        .iter()
        .find(|(id, _)| *id == vendor_id)
        .map(|(_, name)| *name)
}

/// The udev rule that gives every user read-write access to a vendor's USB devices.
pub fn udev_rule(vendor_id: u16) -> String {
    format!("SUBSYSTEM==\"usb\", ATTR{{idVendor}}==\"{vendor_id:04x}\", MODE=\"0666\"")
}

/// What to tell a user who may not open a vendor's devices.
pub fn permission_advice(vendor_id: u16) -> String {
    format!(
        "this user may not open the device; on Linux add the udev rule\n    {}\nto /etc/udev/rules.d/99-tprf-usbtmc.rules, run `sudo udevadm control --reload-rules && sudo udevadm trigger`, and re-plug the instrument",
        udev_rule(vendor_id)
    )
}

/// Why a USB instrument could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum UsbOpenError {
    #[error("cannot list USB devices ({detail}); is USB available on this machine?")]
    Enumerate { detail: String },
    #[error(
        "{resource}: no USB device {vendor_id:04x}:{product_id:04x} with serial number `{serial}`{}",
        others_text(.others)
    )]
    NotFound {
        resource: String,
        vendor_id: u16,
        product_id: u16,
        serial: String,
        /// Serial numbers of devices with the same ids that are present.
        others: Vec<String>,
    },
    #[error(
        "{resource}: the device has no USBTMC interface (class 0xFE, subclass 0x03){}",
        match .interface { Some(n) => format!(" numbered {n}"), None => String::new() }
    )]
    NoUsbtmcInterface {
        resource: String,
        interface: Option<u8>,
    },
    #[error("{resource}: {}", permission_advice(*.vendor_id))]
    PermissionDenied { resource: String, vendor_id: u16 },
    #[error(
        "{resource}: the USBTMC interface is busy (another program, or a kernel driver that could not be detached, holds it): {detail}"
    )]
    Busy { resource: String, detail: String },
    #[error("{resource}: the USBTMC interface lacks a bulk-{direction} endpoint")]
    MissingEndpoint {
        resource: String,
        direction: &'static str,
    },
    #[error("{resource}: cannot open the device: {detail}")]
    Open { resource: String, detail: String },
}

fn others_text(others: &[String]) -> String {
    if others.is_empty() {
        " (is it plugged in and switched on? `tprf devices` lists what is connected)".into()
    } else {
        format!(
            "; devices with these ids have serial numbers {}",
            others
                .iter()
                .map(|s| format!("`{s}`"))
                .collect::<Vec<_>>()
                .join(", ")
        )
    }
}

/// A claimed USBTMC interface of a real device.
pub struct NusbBulk {
    interface: nusb::Interface,
    bulk_in: nusb::Endpoint<Bulk, In>,
    bulk_out: nusb::Endpoint<Bulk, Out>,
    endpoints: Endpoints,
}

impl NusbBulk {
    /// Find and claim the USBTMC interface of the device with these ids and serial number.
    pub fn open(
        resource: &str,
        vendor_id: u16,
        product_id: u16,
        serial: &str,
        interface_number: Option<u8>,
    ) -> Result<NusbBulk, UsbOpenError> {
        let devices: Vec<nusb::DeviceInfo> = nusb::list_devices()
            .wait()
            .map_err(|e| UsbOpenError::Enumerate {
                detail: e.to_string(),
            })?
            .filter(|d| d.vendor_id() == vendor_id && d.product_id() == product_id)
            .collect();
        let Some(info) = devices
            .iter()
            .find(|d| d.serial_number() == Some(serial))
            .or_else(|| {
                devices.iter().find(|d| {
                    d.serial_number()
                        .is_some_and(|s| s.eq_ignore_ascii_case(serial))
                })
            })
        else {
            return Err(UsbOpenError::NotFound {
                resource: resource.into(),
                vendor_id,
                product_id,
                serial: serial.into(),
                others: devices
                    .iter()
                    .map(|d| d.serial_number().unwrap_or("(none)").to_string())
                    .collect(),
            });
        };
        let usbtmc = info
            .interfaces()
            .find(|i| {
                i.class() == USBTMC_CLASS
                    && i.subclass() == USBTMC_SUBCLASS
                    && interface_number.is_none_or(|n| i.interface_number() == n)
            })
            .map(|i| i.interface_number())
            .ok_or_else(|| UsbOpenError::NoUsbtmcInterface {
                resource: resource.into(),
                interface: interface_number,
            })?;
        let open_error = |e: nusb::Error| match e.kind() {
            nusb::ErrorKind::PermissionDenied => UsbOpenError::PermissionDenied {
                resource: resource.into(),
                vendor_id,
            },
            nusb::ErrorKind::Busy => UsbOpenError::Busy {
                resource: resource.into(),
                detail: e.to_string(),
            },
            _ => UsbOpenError::Open {
                resource: resource.into(),
                detail: e.to_string(),
            },
        };
        let device = info.open().wait().map_err(open_error)?;
        let interface = match kernel_driver(info, usbtmc) {
            Some(driver) => {
                eprintln!(
                    "tprf: detaching the kernel driver `{driver}` from interface {usbtmc} of {resource} to talk to the instrument directly (re-plug it to give it back to the kernel)"
                );
                device.detach_and_claim_interface(usbtmc).wait()
            }
            // sysfs may not say (unreadable, or not Linux); a busy interface then most likely
            // has a kernel driver on it.
            None => match device.claim_interface(usbtmc).wait() {
                Err(e) if e.kind() == nusb::ErrorKind::Busy && cfg!(target_os = "linux") => {
                    eprintln!(
                        "tprf: interface {usbtmc} of {resource} is busy; detaching its kernel driver to talk to the instrument directly (re-plug it to give it back to the kernel)"
                    );
                    device.detach_and_claim_interface(usbtmc).wait()
                }
                other => other,
            },
        }
        .map_err(open_error)?;
        let descriptor = interface.descriptor();
        let bulk_endpoints: Vec<(u8, nusb::transfer::Direction)> = descriptor
            .iter()
            .flat_map(|d| d.endpoints())
            .filter(|e| e.transfer_type() == nusb::descriptors::TransferType::Bulk)
            .map(|e| (e.address(), e.direction()))
            .collect();
        let find = |direction: nusb::transfer::Direction, name: &'static str| {
            bulk_endpoints
                .iter()
                .find(|(_, d)| *d == direction)
                .map(|(address, _)| *address)
                .ok_or(UsbOpenError::MissingEndpoint {
                    resource: resource.into(),
                    direction: name,
                })
        };
        let in_address = find(nusb::transfer::Direction::In, "IN")?;
        let out_address = find(nusb::transfer::Direction::Out, "OUT")?;
        let bulk_in = interface
            .endpoint::<Bulk, In>(in_address)
            .map_err(open_error)?;
        let bulk_out = interface
            .endpoint::<Bulk, Out>(out_address)
            .map_err(open_error)?;
        Ok(NusbBulk {
            interface,
            bulk_in,
            bulk_out,
            endpoints: Endpoints {
                interface: usbtmc,
                bulk_in: in_address,
                bulk_out: out_address,
            },
        })
    }
}

/// The kernel driver bound to `interface` of the device, read from sysfs (Linux only).
#[cfg(target_os = "linux")]
fn kernel_driver(info: &nusb::DeviceInfo, interface: u8) -> Option<String> {
    let device_dir = info.sysfs_path();
    let device_name = device_dir.file_name()?.to_str()?.to_string();
    // Interface directories are named `<device>:<configuration>.<interface>`.
    let suffix = format!(".{interface}");
    std::fs::read_dir(device_dir)
        .ok()?
        .filter_map(Result::ok)
        .find(|entry| {
            entry.file_name().to_str().is_some_and(|name| {
                name.starts_with(&format!("{device_name}:")) && name.ends_with(&suffix)
            })
        })
        .and_then(|entry| std::fs::read_link(entry.path().join("driver")).ok())
        .and_then(|target| target.file_name()?.to_str().map(str::to_string))
}

#[cfg(not(target_os = "linux"))]
fn kernel_driver(_info: &nusb::DeviceInfo, _interface: u8) -> Option<String> {
    None
}

fn transfer_error(error: TransferError, doing: &str) -> io::Error {
    match error {
        // transfer_blocking cancels a transfer that outlives its timeout.
        TransferError::Cancelled => {
            io::Error::new(io::ErrorKind::TimedOut, format!("{doing} timed out"))
        }
        TransferError::Stall => io::Error::new(
            io::ErrorKind::BrokenPipe,
            format!("{doing}: the device stalled the endpoint"),
        ),
        TransferError::Disconnected => io::Error::new(
            io::ErrorKind::NotConnected,
            format!("{doing}: the device was disconnected"),
        ),
        other => io::Error::other(format!("{doing}: {other}")),
    }
}

impl UsbBulk for NusbBulk {
    fn bulk_out(&mut self, data: &[u8], timeout: Duration) -> io::Result<()> {
        let completion = self.bulk_out.transfer_blocking(Buffer::from(data), timeout);
        completion
            .status
            .map_err(|e| transfer_error(e, "bulk-OUT transfer"))
    }

    fn bulk_in(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        let completion = self
            .bulk_in
            .transfer_blocking(Buffer::new(buf.len()), timeout);
        completion
            .status
            .map_err(|e| transfer_error(e, "bulk-IN transfer"))?;
        let n = completion
            .actual_len
            .min(buf.len())
            .min(completion.buffer.len());
        buf[..n].copy_from_slice(&completion.buffer[..n]);
        Ok(n)
    }

    fn control_in(&mut self, request: ControlRequest, timeout: Duration) -> io::Result<Vec<u8>> {
        let recipient = match request.request_type {
            TYPE_CLASS_ENDPOINT_IN => Recipient::Endpoint,
            TYPE_CLASS_INTERFACE_IN => Recipient::Interface,
            other => {
                return Err(io::Error::new(
                    io::ErrorKind::InvalidInput,
                    format!("unsupported bmRequestType 0x{other:02X}"),
                ));
            }
        };
        self.interface
            .control_in(
                ControlIn {
                    control_type: ControlType::Class,
                    recipient,
                    request: request.request,
                    value: request.value,
                    index: request.index,
                    length: request.length,
                },
                timeout,
            )
            .wait()
            .map_err(|e| transfer_error(e, &format!("control request {}", request.request)))
    }

    fn clear_halt(&mut self, endpoint: u8) -> io::Result<()> {
        let result = if endpoint == self.endpoints.bulk_out {
            self.bulk_out.clear_halt().wait()
        } else {
            self.bulk_in.clear_halt().wait()
        };
        result.map_err(io::Error::from)
    }

    fn max_packet_size(&self) -> usize {
        self.bulk_in.max_packet_size()
    }

    fn endpoints(&self) -> Endpoints {
        self.endpoints
    }
}

/// A USB device worth showing in `tprf devices`: it has a USBTMC interface, or its vendor
/// makes oscilloscopes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UsbInstrumentInfo {
    pub vendor_id: u16,
    pub product_id: u16,
    pub serial: Option<String>,
    pub manufacturer: Option<String>,
    pub product: Option<String>,
    /// Interface numbers of its USBTMC interfaces (empty if none was seen).
    pub usbtmc_interfaces: Vec<u8>,
    /// Whether this user could open it; `Err` carries the advice to print.
    pub access: Result<(), String>,
}

impl UsbInstrumentInfo {
    /// "Rigol DS1054Z": the maker as this tool knows the vendor (else as the device says), and
    /// the product name the device gives.
    pub fn maker_and_model(&self) -> String {
        let maker = known_vendor(self.vendor_id)
            .map(str::to_string)
            .or(self.manufacturer.clone())
            .unwrap_or_else(|| "unknown maker".into());
        match &self.product {
            Some(model) => format!("{maker} {model}"),
            None => maker,
        }
    }

    /// The resource string that opens it, when it has what one needs.
    pub fn resource(&self) -> Option<crate::device::resource::Resource> {
        let serial = self.serial.clone()?;
        if self.usbtmc_interfaces.is_empty() {
            return None;
        }
        Some(crate::device::resource::Resource::Usb {
            board: 0,
            vendor_id: self.vendor_id,
            product_id: self.product_id,
            serial,
            interface: (self.usbtmc_interfaces.len() > 1).then(|| self.usbtmc_interfaces[0]),
        })
    }
}

/// List USB instruments. `Err` when USB cannot be enumerated at all (no /sys/bus/usb).
pub fn list_instruments() -> io::Result<Vec<UsbInstrumentInfo>> {
    let devices = nusb::list_devices().wait().map_err(io::Error::from)?;
    let mut found = Vec::new();
    for info in devices {
        let usbtmc_interfaces: Vec<u8> = info
            .interfaces()
            .filter(|i| i.class() == USBTMC_CLASS && i.subclass() == USBTMC_SUBCLASS)
            .map(|i| i.interface_number())
            .collect();
        if usbtmc_interfaces.is_empty() && known_vendor(info.vendor_id()).is_none() {
            continue;
        }
        // Opening the device node claims nothing; it only tells whether we may.
        let access = match info.open().wait() {
            Ok(_) => Ok(()),
            Err(e) if e.kind() == nusb::ErrorKind::PermissionDenied => {
                Err(permission_advice(info.vendor_id()))
            }
            Err(e) => Err(format!("cannot open it: {e}")),
        };
        found.push(UsbInstrumentInfo {
            vendor_id: info.vendor_id(),
            product_id: info.product_id(),
            serial: info.serial_number().map(str::to_string),
            manufacturer: info.manufacturer_string().map(str::to_string),
            product: info.product_string().map(str::to_string),
            usbtmc_interfaces,
            access,
        });
    }
    Ok(found)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn udev_rule_names_the_vendor_in_lower_case_hex() {
        assert_eq!(
            udev_rule(0x1AB1),
            r#"SUBSYSTEM=="usb", ATTR{idVendor}=="1ab1", MODE="0666""#
        );
        let advice = permission_advice(0xF4EC);
        assert!(advice.contains(r#"ATTR{idVendor}=="f4ec""#), "{advice}");
        assert!(advice.contains("udevadm"), "{advice}");
    }

    #[test]
    fn known_vendors_cover_the_four_scope_makers() {
        assert_eq!(known_vendor(0x1AB1), Some("Rigol"));
        assert_eq!(known_vendor(0xF4ED), Some("Siglent"));
        assert_eq!(known_vendor(0x2A8D), Some("Keysight"));
        assert_eq!(known_vendor(0x0699), Some("Tektronix"));
        assert_eq!(known_vendor(0x1234), None);
    }

    #[test]
    fn missing_device_message_lists_what_is_there() {
        let err = UsbOpenError::NotFound {
            resource: "USB0::0x1AB1::0x04CE::A::INSTR".into(),
            vendor_id: 0x1AB1,
            product_id: 0x04CE,
            serial: "A".into(),
            others: vec!["B".into()],
        };
        assert_eq!(
            err.to_string(),
            "USB0::0x1AB1::0x04CE::A::INSTR: no USB device 1ab1:04ce with serial number `A`; devices with these ids have serial numbers `B`"
        );
    }

    #[test]
    fn opening_an_absent_device_is_an_error_not_a_panic() {
        // No hardware here: either USB cannot be listed, or the device is not among those
        // listed. Both must be errors with a message.
        let err = match NusbBulk::open(
            "USB0::0x1AB1::0x04CE::NOPE::INSTR",
            0x1AB1,
            0x04CE,
            "NOPE",
            None,
        ) {
            Ok(_) => panic!("a Rigol with serial NOPE is attached to this machine?"),
            Err(err) => err,
        };
        assert!(
            matches!(
                err,
                UsbOpenError::Enumerate { .. } | UsbOpenError::NotFound { .. }
            ),
            "{err:?}"
        );
        assert!(!err.to_string().is_empty());
    }
}
