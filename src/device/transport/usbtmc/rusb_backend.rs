//! The libusb backend for USBTMC (cargo feature `libusb`, through `rusb` with libusb built
//! from source): the same [`UsbBulk`] operations as the nusb backend, for platforms or setups
//! where nusb cannot reach a device. Opening follows the same steps: find the device by ids
//! and serial number, find the USBTMC interface, detach a kernel driver (saying so on stderr),
//! claim the interface, find its bulk endpoints.

use super::control::ControlRequest;
use super::nusb_backend::{USBTMC_CLASS, USBTMC_SUBCLASS, UsbOpenError};
use super::{Endpoints, UsbBulk};
use rusb::UsbContext;
use std::io;
use std::time::Duration;

/// A claimed USBTMC interface through libusb.
pub struct RusbBulk {
    handle: rusb::DeviceHandle<rusb::Context>,
    endpoints: Endpoints,
    max_packet_size: usize,
}

fn libusb_error(error: rusb::Error, doing: &str) -> io::Error {
    let kind = match error {
        rusb::Error::Timeout => io::ErrorKind::TimedOut,
        rusb::Error::Pipe => io::ErrorKind::BrokenPipe,
        rusb::Error::NoDevice => io::ErrorKind::NotConnected,
        rusb::Error::Access => io::ErrorKind::PermissionDenied,
        rusb::Error::InvalidParam => io::ErrorKind::InvalidInput,
        rusb::Error::Interrupted => io::ErrorKind::Interrupted,
        _ => io::ErrorKind::Other,
    };
    io::Error::new(kind, format!("{doing}: {error} (libusb)"))
}

impl RusbBulk {
    pub fn open(
        resource: &str,
        vendor_id: u16,
        product_id: u16,
        serial: &str,
        interface_number: Option<u8>,
    ) -> Result<RusbBulk, UsbOpenError> {
        let open_error = |e: rusb::Error| match e {
            rusb::Error::Access => UsbOpenError::PermissionDenied {
                resource: resource.into(),
                vendor_id,
            },
            rusb::Error::Busy => UsbOpenError::Busy {
                resource: resource.into(),
                detail: e.to_string(),
            },
            _ => UsbOpenError::Open {
                resource: resource.into(),
                detail: format!("{e} (libusb)"),
            },
        };
        // An own context rather than rusb's global one, whose creation panics when libusb
        // cannot start (no /dev/bus/usb, as in a container).
        let enumerate_error = |e: rusb::Error| UsbOpenError::Enumerate {
            detail: format!("{e} (libusb)"),
        };
        let context = rusb::Context::new().map_err(enumerate_error)?;
        let devices = context.devices().map_err(enumerate_error)?;
        let mut others = Vec::new();
        let mut refused = None;
        for device in devices.iter() {
            let Ok(descriptor) = device.device_descriptor() else {
                continue;
            };
            if descriptor.vendor_id() != vendor_id || descriptor.product_id() != product_id {
                continue;
            }
            let handle = match device.open() {
                Ok(handle) => handle,
                // Another device with the same ids may be the one asked for.
                Err(e) => {
                    refused = Some(e);
                    continue;
                }
            };
            let found_serial = handle
                .read_serial_number_string_ascii(&descriptor)
                .unwrap_or_default();
            if !found_serial.eq_ignore_ascii_case(serial) {
                others.push(found_serial);
                continue;
            }
            let config = device.active_config_descriptor().map_err(open_error)?;
            let usbtmc = config
                .interfaces()
                .flat_map(|interface| interface.descriptors())
                .find(|alt| {
                    alt.class_code() == USBTMC_CLASS
                        && alt.sub_class_code() == USBTMC_SUBCLASS
                        && interface_number.is_none_or(|n| alt.interface_number() == n)
                })
                .ok_or_else(|| UsbOpenError::NoUsbtmcInterface {
                    resource: resource.into(),
                    interface: interface_number,
                })?;
            let number = usbtmc.interface_number();
            let mut bulk_in = None;
            let mut bulk_out = None;
            for endpoint in usbtmc.endpoint_descriptors() {
                if endpoint.transfer_type() != rusb::TransferType::Bulk {
                    continue;
                }
                match endpoint.direction() {
                    rusb::Direction::In => {
                        bulk_in = Some((endpoint.address(), endpoint.max_packet_size()))
                    }
                    rusb::Direction::Out => bulk_out = Some(endpoint.address()),
                }
            }
            let (in_address, max_packet) = bulk_in.ok_or(UsbOpenError::MissingEndpoint {
                resource: resource.into(),
                direction: "IN",
            })?;
            let out_address = bulk_out.ok_or(UsbOpenError::MissingEndpoint {
                resource: resource.into(),
                direction: "OUT",
            })?;
            if handle.kernel_driver_active(number).unwrap_or(false) {
                eprintln!(
                    "tprf: detaching the kernel driver from interface {number} of {resource} to talk to the instrument directly (re-plug it to give it back to the kernel)"
                );
                handle.detach_kernel_driver(number).map_err(open_error)?;
            }
            handle.claim_interface(number).map_err(open_error)?;
            return Ok(RusbBulk {
                handle,
                endpoints: Endpoints {
                    interface: number,
                    bulk_in: in_address,
                    bulk_out: out_address,
                },
                max_packet_size: usize::from(max_packet),
            });
        }
        if let Some(error) = refused {
            return Err(open_error(error));
        }
        Err(UsbOpenError::NotFound {
            resource: resource.into(),
            vendor_id,
            product_id,
            serial: serial.into(),
            others,
        })
    }
}

impl UsbBulk for RusbBulk {
    fn bulk_out(&mut self, data: &[u8], timeout: Duration) -> io::Result<()> {
        let mut sent = 0;
        while sent < data.len() {
            let n = self
                .handle
                .write_bulk(self.endpoints.bulk_out, &data[sent..], timeout)
                .map_err(|e| libusb_error(e, "bulk-OUT transfer"))?;
            if n == 0 {
                return Err(io::Error::new(
                    io::ErrorKind::WriteZero,
                    "bulk-OUT transfer accepted no bytes",
                ));
            }
            sent += n;
        }
        Ok(())
    }

    fn bulk_in(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        self.handle
            .read_bulk(self.endpoints.bulk_in, buf, timeout)
            .map_err(|e| libusb_error(e, "bulk-IN transfer"))
    }

    fn control_in(&mut self, request: ControlRequest, timeout: Duration) -> io::Result<Vec<u8>> {
        let mut reply = vec![0u8; usize::from(request.length)];
        let n = self
            .handle
            .read_control(
                request.request_type,
                request.request,
                request.value,
                request.index,
                &mut reply,
                timeout,
            )
            .map_err(|e| libusb_error(e, &format!("control request {}", request.request)))?;
        reply.truncate(n);
        Ok(reply)
    }

    fn clear_halt(&mut self, endpoint: u8) -> io::Result<()> {
        self.handle
            .clear_halt(endpoint)
            .map_err(|e| libusb_error(e, "clearing an endpoint halt"))
    }

    fn max_packet_size(&self) -> usize {
        self.max_packet_size
    }

    fn endpoints(&self) -> Endpoints {
        self.endpoints
    }
}

impl Drop for RusbBulk {
    fn drop(&mut self) {
        let _ = self.handle.release_interface(self.endpoints.interface);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn opening_an_absent_device_through_libusb_is_an_error() {
        match RusbBulk::open(
            "USB0::0x1AB1::0x04CE::NOPE::INSTR",
            0x1AB1,
            0x04CE,
            "NOPE",
            None,
        ) {
            Ok(_) => panic!("a Rigol with serial NOPE is attached to this machine?"),
            Err(err) => assert!(
                matches!(
                    err,
                    UsbOpenError::Enumerate { .. } | UsbOpenError::NotFound { .. }
                ),
                "{err:?}"
            ),
        }
    }
}
