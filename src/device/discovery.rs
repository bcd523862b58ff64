//! What instruments this machine can reach: USB test instruments (through nusb) and serial
//! ports (through serialport), each with the resource string that opens it. `tprf devices`
//! prints this, with the simulated scopes (`mock::MOCK_DEVICES`) after it.

use crate::device::resource::Resource;
use crate::device::transport::usbtmc::nusb_backend::{self, UsbInstrumentInfo};

/// A serial port and, for USB-serial adapters, who made it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SerialPortEntry {
    pub port: String,
    /// "USB 2341:0043 Arduino Uno (serial 75830)", "PCI", "Bluetooth", or empty.
    pub kind: String,
    /// The USB vendor id, for a USB-serial port.
    pub usb_vendor_id: Option<u16>,
    /// The USB product id and product string, for a USB-serial port.
    pub usb_product_id: Option<u16>,
    pub usb_product: Option<String>,
}

/// tprf's own rig firmware (firmware/rp2040) enumerates with pid.codes' shared test ids
/// (0x1209:0x0001), which other development boards use too, so the product string it sends
/// ("tprf rig ...") is what identifies it.
pub const TPRF_RIG_USB_IDS: (u16, u16) = (0x1209, 0x0001);
pub const TPRF_RIG_PRODUCT_PREFIX: &str = "tprf rig";

/// USB vendor ids of the boards the ams TMF882x Arduino driver runs on: Arduino (0x2341, and
/// 0x2A03 of the former arduino.org) and Raspberry Pi (0x2E8A, the RP2040 boards). Another
/// board with the driver is not recognised; its port is still listed.
pub const SENSOR_BRIDGE_VENDORS: &[(u16, &str)] = &[
    (0x2341, "Arduino"),
    (0x2A03, "Arduino"),
    (0x2E8A, "Raspberry Pi (RP2040)"),
];

impl SerialPortEntry {
    /// Whether the port is tprf's own rig firmware (its USB ids and product string).
    pub fn is_tprf_rig(&self) -> bool {
        (self.usb_vendor_id, self.usb_product_id)
            == (Some(TPRF_RIG_USB_IDS.0), Some(TPRF_RIG_USB_IDS.1))
            && self
                .usb_product
                .as_deref()
                .is_some_and(|p| p.starts_with(TPRF_RIG_PRODUCT_PREFIX))
    }

    /// The board maker, when the port is on a board that may run the ams TMF882x driver.
    pub fn sensor_bridge_maker(&self) -> Option<&'static str> {
        let vid = self.usb_vendor_id?;
        SENSOR_BRIDGE_VENDORS
            .iter()
            .find(|(v, _)| *v == vid)
            .map(|(_, maker)| *maker)
    }
}

impl SerialPortEntry {
    pub fn resource(&self) -> Resource {
        Resource::Serial {
            port: self.port.clone(),
            settings: None,
        }
    }
}

/// Everything found; a part that could not be listed holds the reason instead.
#[derive(Debug)]
pub struct Discovery {
    pub usb: Result<Vec<UsbInstrumentInfo>, String>,
    pub serial: Result<Vec<SerialPortEntry>, String>,
}

pub fn discover() -> Discovery {
    Discovery {
        usb: nusb_backend::list_instruments().map_err(|e| e.to_string()),
        serial: list_serial_ports(),
    }
}

pub fn list_serial_ports() -> Result<Vec<SerialPortEntry>, String> {
    // serialport's sysfs scan (the build without libudev) panics when /sys/class/tty is
    // missing, as in some containers; ask first.
    #[cfg(target_os = "linux")]
    if !std::path::Path::new("/sys/class/tty").is_dir() {
        return Err("/sys/class/tty is missing, so serial ports cannot be listed".into());
    }
    let ports = serialport::available_ports().map_err(|e| e.to_string())?;
    let mut entries: Vec<SerialPortEntry> = ports
        .into_iter()
        .map(|info| SerialPortEntry {
            port: info.port_name,
            usb_vendor_id: match &info.port_type {
                serialport::SerialPortType::UsbPort(usb) => Some(usb.vid),
                _ => None,
            },
            usb_product_id: match &info.port_type {
                serialport::SerialPortType::UsbPort(usb) => Some(usb.pid),
                _ => None,
            },
            usb_product: match &info.port_type {
                serialport::SerialPortType::UsbPort(usb) => usb.product.clone(),
                _ => None,
            },
            kind: match info.port_type {
                serialport::SerialPortType::UsbPort(usb) => {
                    let mut kind = format!("USB {:04x}:{:04x}", usb.vid, usb.pid);
                    for text in [usb.manufacturer, usb.product].into_iter().flatten() {
                        kind.push(' ');
                        kind.push_str(&text);
                    }
                    if let Some(serial) = usb.serial_number {
                        kind.push_str(&format!(" (serial {serial})"));
                    }
                    kind
                }
                serialport::SerialPortType::PciPort => "PCI".into(),
                serialport::SerialPortType::BluetoothPort => "Bluetooth".into(),
                serialport::SerialPortType::Unknown => String::new(),
            },
        })
        .collect();
    entries.sort_by(|a, b| a.port.cmp(&b.port));
    Ok(entries)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arduino_and_rp2040_ports_are_named_as_possible_sensor_bridges() {
        let entry = |vid| SerialPortEntry {
            port: "/dev/ttyACM0".into(),
            kind: String::new(),
            usb_vendor_id: vid,
            usb_product_id: None,
            usb_product: None,
        };
        assert_eq!(entry(Some(0x2341)).sensor_bridge_maker(), Some("Arduino"));
        assert_eq!(
            entry(Some(0x2E8A)).sensor_bridge_maker(),
            Some("Raspberry Pi (RP2040)")
        );
        assert_eq!(entry(Some(0x0403)).sensor_bridge_maker(), None);
        assert_eq!(entry(None).sensor_bridge_maker(), None);
    }

    #[test]
    fn the_rig_is_known_by_its_ids_and_product_string() {
        let entry = |pid, product: Option<&str>| SerialPortEntry {
            port: "/dev/ttyACM0".into(),
            kind: String::new(),
            usb_vendor_id: Some(0x1209),
            usb_product_id: Some(pid),
            usb_product: product.map(str::to_string),
        };
        assert!(entry(0x0001, Some("tprf rig (RP2040)")).is_tprf_rig());
        // Another board on the shared test ids, or the right string on other ids, is not it.
        assert!(!entry(0x0001, Some("my test board")).is_tprf_rig());
        assert!(!entry(0x0001, None).is_tprf_rig());
        assert!(!entry(0x0002, Some("tprf rig (RP2040)")).is_tprf_rig());
    }

    #[test]
    fn discovery_on_a_machine_without_instruments_does_not_fail() {
        let found = discover();
        // Either list may be an error here (no USB in a container); what matters is that
        // each is a value, and that a listed serial port yields an openable resource string.
        if let Ok(ports) = &found.serial {
            for port in ports {
                let text = port.resource().to_string();
                assert!(crate::device::resource::parse(&text).is_ok(), "{text}");
            }
        }
    }
}
