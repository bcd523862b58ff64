//! Resource strings: the names users give instruments, in the VISA form they know
//! (`USB0::0x1AB1::0x04CE::DS1ZA000000::INSTR`, `TCPIP0::192.168.1.10::5025::SOCKET`,
//! `TCPIP0::192.168.1.10::INSTR` (VXI-11), `TCPIP0::192.168.1.10::hislip0::INSTR` (HiSLIP),
//! `ASRL/dev/ttyACM0::INSTR`) plus this tool's `mock::NAME` and `replay::PATH`.
//!
//! A LAN instrument's port may follow a comma, as pyvisa-py writes it: the VXI-11 core
//! channel's after the host (`TCPIP0::127.0.0.1,40111::inst0::INSTR`, skipping the portmapper)
//! and the HiSLIP server's after the sub-address (`TCPIP0::127.0.0.1::hislip0,4880::INSTR`).
//!
//! Parsing is strict and every error names the part of the string that is wrong. Keywords are
//! case-insensitive as in VISA; [`Resource`]'s `Display` writes the canonical form (upper-case
//! keywords, board number shown, hex ids, `::INSTR` present), and parsing that form gives back an
//! equal value, so a resource stored in a capture file names the same device when read back.

use std::fmt;
use std::net::{IpAddr, Ipv4Addr, Ipv6Addr};
use std::path::PathBuf;
use std::str::FromStr;

/// One instrument, named the way a user writes it on the command line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Resource {
    /// A USBTMC instrument: `USB<board>::<vendor id>::<product id>::<serial>[::<interface>][::INSTR]`.
    Usb {
        board: u16,
        vendor_id: u16,
        product_id: u16,
        serial: String,
        /// The USB interface number, when the device has more than one USBTMC interface.
        interface: Option<u8>,
    },
    /// Raw SCPI over a TCP socket: `TCPIP<board>::<host>::<port>::SOCKET`.
    Tcp { board: u16, host: Host, port: u16 },
    /// VXI-11: `TCPIP<board>::<host>[,<core port>][::<device>][::INSTR]`, the device
    /// `inst0` when none is named. Without a core port, the portmapper says where it is.
    Vxi11 {
        board: u16,
        host: Host,
        core_port: Option<u16>,
        device: String,
    },
    /// HiSLIP: `TCPIP<board>::<host>::hislip<n>[,<port>][::INSTR]`, port 4880 when none is
    /// named.
    Hislip {
        board: u16,
        host: Host,
        sub_address: String,
        port: Option<u16>,
    },
    /// A serial port: `ASRL<port>[::<settings>]::INSTR`, the port a device path (`/dev/ttyACM0`)
    /// or a Windows name (`COM3`).
    Serial {
        port: String,
        /// Line settings written into the resource (`::115200,8N1::`); `None` means the defaults
        /// of [`SerialSettings::default`].
        settings: Option<SerialSettings>,
    },
    /// A simulated instrument in this process: `mock::rigol-ds1000z`.
    Mock { name: String },
    /// A recorded capture served as an instrument: `replay::captures/plane`.
    Replay { path: PathBuf },
}

/// The host part of a TCP resource.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Host {
    Ip(IpAddr),
    /// A DNS name, kept as written.
    Name(String),
}

impl fmt::Display for Host {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Host::Ip(IpAddr::V4(ip)) => write!(f, "{ip}"),
            Host::Ip(IpAddr::V6(ip)) => write!(f, "[{ip}]"),
            Host::Name(name) => f.write_str(name),
        }
    }
}

impl Host {
    /// The form `std::net` resolves: IPv6 without brackets.
    pub fn to_socket_host(&self) -> String {
        match self {
            Host::Ip(ip) => ip.to_string(),
            Host::Name(name) => name.clone(),
        }
    }
}

/// Serial line settings: baud rate, frame and flow control, written `115200,8N1[,rtscts]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SerialSettings {
    pub baud: u32,
    pub data_bits: u8,
    pub parity: Parity,
    pub stop_bits: u8,
    pub flow: FlowControl,
}

impl Default for SerialSettings {
    /// VISA's defaults for a serial instrument: 9600 baud, 8 data bits, no parity, 1 stop bit,
    /// no flow control.
    fn default() -> Self {
        SerialSettings {
            baud: 9600,
            data_bits: 8,
            parity: Parity::None,
            stop_bits: 1,
            flow: FlowControl::None,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Parity {
    None,
    Even,
    Odd,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FlowControl {
    None,
    /// RTS/CTS hardware handshake.
    Hardware,
    /// XON/XOFF.
    Software,
}

impl fmt::Display for SerialSettings {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let parity = match self.parity {
            Parity::None => 'N',
            Parity::Even => 'E',
            Parity::Odd => 'O',
        };
        write!(
            f,
            "{},{}{}{}",
            self.baud, self.data_bits, parity, self.stop_bits
        )?;
        match self.flow {
            FlowControl::None => Ok(()),
            FlowControl::Hardware => f.write_str(",rtscts"),
            FlowControl::Software => f.write_str(",xonxoff"),
        }
    }
}

/// A resource string that could not be parsed: the whole string and what is wrong in it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("resource `{resource}`: {problem}")]
pub struct ResourceError {
    pub resource: String,
    pub problem: ResourceProblem,
}

/// What is wrong in a resource string, naming the part.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ResourceProblem {
    #[error("the resource string is empty")]
    Empty,
    #[error(
        "unknown interface type `{0}`: expected USB, TCPIP, ASRL, mock:: or replay:: (for example USB0::0x1AB1::0x04CE::SERIAL::INSTR or TCPIP0::192.168.1.10::5025::SOCKET)"
    )]
    UnknownInterface(String),
    #[error("the board number `{0}` after the interface type is not a number from 0 to 65535")]
    BadBoard(String),
    #[error(
        "the {field} `{text}` is not a 16-bit number (write it as hex like 0x1AB1 or decimal like 6833)"
    )]
    BadUsbId { field: &'static str, text: String },
    #[error("the {0} is missing")]
    Missing(&'static str),
    #[error("the {0} is empty")]
    EmptyField(&'static str),
    #[error("the serial number `{0}` has a character other than printable ASCII")]
    BadSerialNumber(String),
    #[error("the USB interface number `{0}` is not a number from 0 to 255")]
    BadInterfaceNumber(String),
    #[error("the resource class `{found}` should be `{expected}`")]
    BadClass {
        expected: &'static str,
        found: String,
    },
    #[error("unexpected `{0}` after the end of the resource")]
    Trailing(String),
    #[error(
        "the host `{0}` is neither an IPv4 address, an IPv6 address in brackets ([fe80::1]), nor a host name"
    )]
    BadHost(String),
    #[error("the port `{0}` is not a number from 1 to 65535")]
    BadPort(String),
    #[error(
        "the LAN device name `{0}` must be letters, digits, `_` or `,` (inst0, gpib0,5 or hislip0), at most 64 characters"
    )]
    BadLanDeviceName(String),
    #[error("a port after the host (`{0}`) is only for VXI-11 (TCPIP0::HOST,PORT::inst0::INSTR)")]
    PortAfterHost(String),
    #[error(
        "the serial port `{0}` is a bare number, which names different ports on different systems: write the device path (ASRL/dev/ttyS0::INSTR) or the port name (ASRLCOM1::INSTR)"
    )]
    BareSerialNumber(String),
    #[error("the serial port `{0}` contains a character that cannot be in a port name")]
    BadSerialPort(String),
    #[error(
        "the serial settings `{text}` are wrong ({why}): write BAUD[,FRAME][,FLOW], for example 115200 or 9600,7E1 or 115200,8N1,rtscts"
    )]
    BadSerialSettings { text: String, why: String },
    #[error(
        "the mock name `{0}` must be letters, digits, `-`, `_` or `.` (run `tprf devices` for the list)"
    )]
    BadMockName(String),
}

impl FromStr for Resource {
    type Err = ResourceError;
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        parse(text)
    }
}

/// Parse a resource string; see the module documentation for the accepted forms.
pub fn parse(text: &str) -> Result<Resource, ResourceError> {
    parse_inner(text.trim()).map_err(|problem| ResourceError {
        resource: text.to_string(),
        problem,
    })
}

fn parse_inner(text: &str) -> Result<Resource, ResourceProblem> {
    if text.is_empty() {
        return Err(ResourceProblem::Empty);
    }
    if let Some(rest) = strip_prefix_ignore_case(text, "mock::") {
        return parse_mock(rest);
    }
    if let Some(rest) = strip_prefix_ignore_case(text, "replay::") {
        if rest.is_empty() {
            return Err(ResourceProblem::EmptyField("replay path"));
        }
        return Ok(Resource::Replay {
            path: PathBuf::from(rest),
        });
    }
    // ASRL comes first: its port name follows the keyword directly and may hold digits.
    if let Some(rest) = strip_prefix_ignore_case(text, "ASRL") {
        return parse_serial(rest);
    }
    if let Some(rest) = strip_prefix_ignore_case(text, "TCPIP") {
        let (board, rest) = split_board(rest)?;
        return parse_tcp(board, rest);
    }
    if let Some(rest) = strip_prefix_ignore_case(text, "USB") {
        let (board, rest) = split_board(rest)?;
        return parse_usb(board, rest);
    }
    let keyword = text.split("::").next().unwrap_or(text);
    Err(ResourceProblem::UnknownInterface(keyword.to_string()))
}

fn strip_prefix_ignore_case<'a>(text: &'a str, prefix: &str) -> Option<&'a str> {
    let head = text.get(..prefix.len())?;
    head.eq_ignore_ascii_case(prefix)
        .then(|| &text[prefix.len()..])
}

/// Split `0::rest` (after the keyword) into the board number and the fields after it.
fn split_board(rest: &str) -> Result<(u16, &str), ResourceProblem> {
    let (board_text, fields) = match rest.find("::") {
        Some(at) => (&rest[..at], &rest[at + 2..]),
        None => (rest, ""),
    };
    let board = if board_text.is_empty() {
        0
    } else if board_text.bytes().all(|b| b.is_ascii_digit()) {
        board_text
            .parse()
            .map_err(|_| ResourceProblem::BadBoard(board_text.to_string()))?
    } else {
        return Err(ResourceProblem::BadBoard(board_text.to_string()));
    };
    Ok((board, fields))
}

/// The fields after the board: split on `::`, except inside `[...]` (an IPv6 host).
fn split_fields(text: &str) -> Vec<&str> {
    let bytes = text.as_bytes();
    let mut fields = Vec::new();
    let mut start = 0;
    let mut depth = 0usize;
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'[' => depth += 1,
            b']' => depth = depth.saturating_sub(1),
            b':' if depth == 0 && bytes.get(i + 1) == Some(&b':') => {
                fields.push(&text[start..i]);
                i += 2;
                start = i;
                continue;
            }
            _ => {}
        }
        i += 1;
    }
    fields.push(&text[start..]);
    fields
}

fn parse_usb(board: u16, rest: &str) -> Result<Resource, ResourceProblem> {
    if rest.is_empty() {
        return Err(ResourceProblem::Missing("vendor id"));
    }
    // Plain `::` splitting: a serial number may contain brackets.
    let mut fields: Vec<&str> = rest.split("::").collect();
    // A trailing resource class is optional; when present it must be INSTR.
    if let Some(last) = fields.last() {
        if last.eq_ignore_ascii_case("INSTR") {
            fields.pop();
        } else if last.eq_ignore_ascii_case("RAW") {
            return Err(ResourceProblem::BadClass {
                expected: "INSTR",
                found: last.to_string(),
            });
        }
    }
    let vendor_text = fields.first().copied().unwrap_or("");
    let vendor_id = parse_usb_id("vendor id", vendor_text)?;
    let product_text = fields
        .get(1)
        .copied()
        .ok_or(ResourceProblem::Missing("product id"))?;
    let product_id = parse_usb_id("product id", product_text)?;
    let serial = fields
        .get(2)
        .copied()
        .ok_or(ResourceProblem::Missing("serial number"))?;
    if serial.is_empty() {
        return Err(ResourceProblem::EmptyField("serial number"));
    }
    if !serial.bytes().all(|b| b.is_ascii_graphic() && b != b':') {
        return Err(ResourceProblem::BadSerialNumber(serial.to_string()));
    }
    let interface = match fields.get(3) {
        None => None,
        Some(text) => Some(
            if text.bytes().all(|b| b.is_ascii_digit()) && !text.is_empty() {
                text.parse::<u8>()
                    .map_err(|_| ResourceProblem::BadInterfaceNumber(text.to_string()))?
            } else if fields.len() == 4 {
                // Last field and not a number: most likely a misspelt resource class.
                return Err(ResourceProblem::BadClass {
                    expected: "INSTR",
                    found: text.to_string(),
                });
            } else {
                return Err(ResourceProblem::BadInterfaceNumber(text.to_string()));
            },
        ),
    };
    if let Some(extra) = fields.get(4) {
        return Err(ResourceProblem::Trailing(extra.to_string()));
    }
    Ok(Resource::Usb {
        board,
        vendor_id,
        product_id,
        serial: serial.to_string(),
        interface,
    })
}

fn parse_usb_id(field: &'static str, text: &str) -> Result<u16, ResourceProblem> {
    if text.is_empty() {
        return Err(ResourceProblem::EmptyField(field));
    }
    let bad = || ResourceProblem::BadUsbId {
        field,
        text: text.to_string(),
    };
    let hex = strip_prefix_ignore_case(text, "0x");
    match hex {
        Some(digits) if !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_hexdigit()) => {
            u16::from_str_radix(digits, 16).map_err(|_| bad())
        }
        Some(_) => Err(bad()),
        None if text.bytes().all(|b| b.is_ascii_digit()) => text.parse().map_err(|_| bad()),
        None => Err(bad()),
    }
}

fn parse_tcp(board: u16, rest: &str) -> Result<Resource, ResourceProblem> {
    if rest.is_empty() {
        return Err(ResourceProblem::Missing("host"));
    }
    let fields = split_fields(rest);
    let (host_text, host_port) = split_port(fields[0])?;
    let host = parse_host(host_text)?;
    let vxi11 = |device: &str, class: Option<&&str>, extra: Option<&&str>| {
        check_instr_class(class, extra)?;
        Ok(Resource::Vxi11 {
            board,
            host: host.clone(),
            core_port: host_port,
            device: device.to_string(),
        })
    };
    let Some(second) = fields.get(1).copied() else {
        // `TCPIP0::host`: VXI-11, the device inst0.
        return vxi11(DEFAULT_VXI11_DEVICE, None, None);
    };
    if second.eq_ignore_ascii_case("INSTR") {
        return vxi11(DEFAULT_VXI11_DEVICE, None, fields.get(2));
    }
    if strip_prefix_ignore_case(second, "hislip").is_some() {
        if host_port.is_some() {
            return Err(ResourceProblem::PortAfterHost(fields[0].to_string()));
        }
        let (name, port) = split_port(second)?;
        check_lan_device_name(name)?;
        check_instr_class(fields.get(2), fields.get(3))?;
        return Ok(Resource::Hislip {
            board,
            host,
            sub_address: name.to_string(),
            port,
        });
    }
    if !second.bytes().all(|b| b.is_ascii_digit()) || second.is_empty() {
        if second.bytes().any(|b| b.is_ascii_alphabetic()) {
            check_lan_device_name(second)?;
            return vxi11(second, fields.get(2), fields.get(3));
        }
        return Err(ResourceProblem::BadPort(second.to_string()));
    }
    if host_port.is_some() {
        return Err(ResourceProblem::PortAfterHost(fields[0].to_string()));
    }
    let port = match second.parse::<u16>() {
        Ok(port) if port != 0 => port,
        _ => return Err(ResourceProblem::BadPort(second.to_string())),
    };
    match fields.get(2) {
        None => {
            return Err(ResourceProblem::Missing(
                "resource class SOCKET after the port",
            ));
        }
        Some(class) if class.eq_ignore_ascii_case("SOCKET") => {}
        Some(class) => {
            return Err(ResourceProblem::BadClass {
                expected: "SOCKET",
                found: class.to_string(),
            });
        }
    }
    if let Some(extra) = fields.get(3) {
        return Err(ResourceProblem::Trailing(extra.to_string()));
    }
    Ok(Resource::Tcp { board, host, port })
}

/// The VXI-11 device a resource without one names (VISA's default LAN device name).
pub const DEFAULT_VXI11_DEVICE: &str = "inst0";

/// `name,PORT` into the name and the port; a name without a comma has no port. The comma
/// looked for is the last one outside brackets (an IPv6 host has none, a GPIB device name
/// `gpib0,5` has its address there, so only a HiSLIP sub-address or a host takes a port).
fn split_port(text: &str) -> Result<(&str, Option<u16>), ResourceProblem> {
    let after_bracket = text.rfind(']').map_or(0, |at| at + 1);
    let Some(comma) = text[after_bracket..]
        .rfind(',')
        .map(|at| at + after_bracket)
    else {
        return Ok((text, None));
    };
    let port_text = &text[comma + 1..];
    match port_text.parse::<u16>() {
        Ok(port) if port != 0 && port_text.bytes().all(|b| b.is_ascii_digit()) => {
            Ok((&text[..comma], Some(port)))
        }
        _ => Err(ResourceProblem::BadPort(port_text.to_string())),
    }
}

fn check_lan_device_name(name: &str) -> Result<(), ResourceProblem> {
    let fine = !name.is_empty()
        && name.len() <= 64
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b',')
        && !name.starts_with(',')
        && !name.ends_with(',');
    if fine {
        Ok(())
    } else {
        Err(ResourceProblem::BadLanDeviceName(name.to_string()))
    }
}

/// After a LAN device name: nothing, or `INSTR` and nothing more.
fn check_instr_class(class: Option<&&str>, extra: Option<&&str>) -> Result<(), ResourceProblem> {
    match class {
        None => Ok(()),
        Some(class) if class.eq_ignore_ascii_case("INSTR") => match extra {
            None => Ok(()),
            Some(extra) => Err(ResourceProblem::Trailing(extra.to_string())),
        },
        Some(class) => Err(ResourceProblem::BadClass {
            expected: "INSTR",
            found: class.to_string(),
        }),
    }
}

fn parse_host(text: &str) -> Result<Host, ResourceProblem> {
    let bad = || ResourceProblem::BadHost(text.to_string());
    if text.is_empty() {
        return Err(ResourceProblem::EmptyField("host"));
    }
    if let Some(inner) = text.strip_prefix('[') {
        let inner = inner.strip_suffix(']').ok_or_else(bad)?;
        return inner
            .parse::<Ipv6Addr>()
            .map(|ip| Host::Ip(IpAddr::V6(ip)))
            .map_err(|_| bad());
    }
    if let Ok(ip) = text.parse::<Ipv4Addr>() {
        return Ok(Host::Ip(IpAddr::V4(ip)));
    }
    // Something made of digits and dots that is not an IPv4 address is a typo, not a name.
    if text.bytes().all(|b| b.is_ascii_digit() || b == b'.') {
        return Err(bad());
    }
    if is_host_name(text) {
        Ok(Host::Name(text.to_string()))
    } else {
        Err(bad())
    }
}

/// RFC 1123 host names: dot-separated labels of letters, digits and inner hyphens (underscores
/// tolerated, as some lab networks use them), at most 253 characters.
fn is_host_name(text: &str) -> bool {
    text.len() <= 253
        && text.split('.').all(|label| {
            !label.is_empty()
                && label.len() <= 63
                && label
                    .bytes()
                    .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_')
                && !label.starts_with('-')
                && !label.ends_with('-')
        })
}

fn parse_serial(rest: &str) -> Result<Resource, ResourceProblem> {
    let mut fields: Vec<&str> = rest.split("::").collect();
    match fields.last() {
        Some(last) if fields.len() > 1 && last.eq_ignore_ascii_case("INSTR") => {
            fields.pop();
        }
        Some(last) if fields.len() > 1 => {
            return Err(ResourceProblem::BadClass {
                expected: "INSTR",
                found: last.to_string(),
            });
        }
        _ => {
            return Err(ResourceProblem::Missing(
                "resource class INSTR after the serial port",
            ));
        }
    }
    let port = fields[0];
    if port.is_empty() {
        return Err(ResourceProblem::EmptyField("serial port"));
    }
    if port.bytes().all(|b| b.is_ascii_digit()) {
        return Err(ResourceProblem::BareSerialNumber(port.to_string()));
    }
    if port.chars().any(|c| c.is_control() || c.is_whitespace()) {
        return Err(ResourceProblem::BadSerialPort(port.to_string()));
    }
    let settings = match fields.get(1) {
        None => None,
        Some(text) => Some(parse_serial_settings(text)?),
    };
    if let Some(extra) = fields.get(2) {
        return Err(ResourceProblem::Trailing(extra.to_string()));
    }
    Ok(Resource::Serial {
        port: port.to_string(),
        settings,
    })
}

fn parse_serial_settings(text: &str) -> Result<SerialSettings, ResourceProblem> {
    let bad = |why: &str| ResourceProblem::BadSerialSettings {
        text: text.to_string(),
        why: why.to_string(),
    };
    let mut parts = text.split(',');
    let baud_text = parts.next().unwrap_or("");
    let baud: u32 = match baud_text.parse() {
        Ok(baud) if baud > 0 && baud_text.bytes().all(|b| b.is_ascii_digit()) => baud,
        _ => {
            return Err(bad(&format!(
                "baud rate `{baud_text}` is not a positive number"
            )));
        }
    };
    let mut settings = SerialSettings {
        baud,
        ..SerialSettings::default()
    };
    if let Some(frame) = parts.next() {
        let frame_bytes = frame.as_bytes();
        if frame_bytes.len() != 3 {
            return Err(bad(&format!(
                "frame `{frame}` should be three characters: data bits, parity, stop bits, like 8N1"
            )));
        }
        settings.data_bits = match frame_bytes[0] {
            b @ b'5'..=b'8' => b - b'0',
            _ => return Err(bad(&format!("data bits in `{frame}` must be 5 to 8"))),
        };
        settings.parity = match frame_bytes[1].to_ascii_uppercase() {
            b'N' => Parity::None,
            b'E' => Parity::Even,
            b'O' => Parity::Odd,
            _ => return Err(bad(&format!("parity in `{frame}` must be N, E or O"))),
        };
        settings.stop_bits = match frame_bytes[2] {
            b'1' => 1,
            b'2' => 2,
            _ => return Err(bad(&format!("stop bits in `{frame}` must be 1 or 2"))),
        };
    }
    if let Some(flow) = parts.next() {
        settings.flow = match flow.to_ascii_lowercase().as_str() {
            "none" => FlowControl::None,
            "rtscts" | "hardware" => FlowControl::Hardware,
            "xonxoff" | "software" => FlowControl::Software,
            _ => {
                return Err(bad(&format!(
                    "flow control `{flow}` must be none, rtscts or xonxoff"
                )));
            }
        };
    }
    if let Some(extra) = parts.next() {
        return Err(bad(&format!("unexpected `{extra}` after the flow control")));
    }
    Ok(settings)
}

fn parse_mock(name: &str) -> Result<Resource, ResourceProblem> {
    if name.is_empty() {
        return Err(ResourceProblem::EmptyField("mock name"));
    }
    if !name
        .bytes()
        .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_' | b'.'))
    {
        return Err(ResourceProblem::BadMockName(name.to_string()));
    }
    Ok(Resource::Mock {
        name: name.to_string(),
    })
}

impl fmt::Display for Resource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Resource::Usb {
                board,
                vendor_id,
                product_id,
                serial,
                interface,
            } => {
                write!(
                    f,
                    "USB{board}::0x{vendor_id:04X}::0x{product_id:04X}::{serial}"
                )?;
                if let Some(interface) = interface {
                    write!(f, "::{interface}")?;
                }
                f.write_str("::INSTR")
            }
            Resource::Tcp { board, host, port } => {
                write!(f, "TCPIP{board}::{host}::{port}::SOCKET")
            }
            Resource::Vxi11 {
                board,
                host,
                core_port,
                device,
            } => {
                write!(f, "TCPIP{board}::{host}")?;
                if let Some(port) = core_port {
                    write!(f, ",{port}")?;
                }
                write!(f, "::{device}::INSTR")
            }
            Resource::Hislip {
                board,
                host,
                sub_address,
                port,
            } => {
                write!(f, "TCPIP{board}::{host}::{sub_address}")?;
                if let Some(port) = port {
                    write!(f, ",{port}")?;
                }
                f.write_str("::INSTR")
            }
            Resource::Serial { port, settings } => {
                write!(f, "ASRL{port}")?;
                if let Some(settings) = settings {
                    write!(f, "::{settings}")?;
                }
                f.write_str("::INSTR")
            }
            Resource::Mock { name } => write!(f, "mock::{name}"),
            Resource::Replay { path } => write!(f, "replay::{}", path.display()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn ok(text: &str) -> Resource {
        match parse(text) {
            Ok(resource) => resource,
            Err(err) => panic!("`{text}` should parse: {err}"),
        }
    }

    fn problem(text: &str) -> ResourceProblem {
        match parse(text) {
            Ok(resource) => panic!("`{text}` should be refused, parsed as {resource:?}"),
            Err(err) => {
                assert_eq!(err.resource, text);
                err.problem
            }
        }
    }

    fn usb(board: u16, vid: u16, pid: u16, serial: &str, interface: Option<u8>) -> Resource {
        Resource::Usb {
            board,
            vendor_id: vid,
            product_id: pid,
            serial: serial.into(),
            interface,
        }
    }

    #[test]
    fn usb_forms() {
        let rigol = usb(0, 0x1AB1, 0x04CE, "DS1ZA000000", None);
        assert_eq!(ok("USB0::0x1AB1::0x04CE::DS1ZA000000::INSTR"), rigol);
        assert_eq!(ok("USB0::0x1AB1::0x04CE::DS1ZA000000"), rigol);
        assert_eq!(ok("usb0::0x1ab1::0x04ce::DS1ZA000000::instr"), rigol);
        assert_eq!(ok("USB::0x1AB1::0x04CE::DS1ZA000000::INSTR"), rigol);
        assert_eq!(ok("USB0::6833::1230::DS1ZA000000::INSTR"), rigol);
        assert_eq!(
            ok("USB3::0xF4EC::0xEE38::SDSMMEBQ4R5097::INSTR"),
            usb(3, 0xF4EC, 0xEE38, "SDSMMEBQ4R5097", None)
        );
        assert_eq!(
            ok("USB0::0x0957::0x1796::MY56310618::0::INSTR"),
            usb(0, 0x0957, 0x1796, "MY56310618", Some(0))
        );
        assert_eq!(
            ok("USB0::0x0957::0x1796::MY56310618::2"),
            usb(0, 0x0957, 0x1796, "MY56310618", Some(2))
        );
        assert_eq!(
            rigol.to_string(),
            "USB0::0x1AB1::0x04CE::DS1ZA000000::INSTR"
        );
    }

    #[test]
    fn usb_malformed() {
        assert_eq!(problem("USB0"), ResourceProblem::Missing("vendor id"));
        assert_eq!(
            problem("USB0::0x1AB1"),
            ResourceProblem::Missing("product id")
        );
        assert_eq!(
            problem("USB0::0x1AB1::0x04CE::INSTR"),
            ResourceProblem::Missing("serial number")
        );
        assert_eq!(
            problem("USBx::0x1AB1::0x04CE::S::INSTR"),
            ResourceProblem::BadBoard("x".into())
        );
        assert_eq!(
            problem("USB99999::0x1AB1::0x04CE::S::INSTR"),
            ResourceProblem::BadBoard("99999".into())
        );
        assert_eq!(
            problem("USB0::0xZZ::0x04CE::S::INSTR"),
            ResourceProblem::BadUsbId {
                field: "vendor id",
                text: "0xZZ".into()
            }
        );
        assert_eq!(
            problem("USB0::0x1AB1::0x104CE::S::INSTR"),
            ResourceProblem::BadUsbId {
                field: "product id",
                text: "0x104CE".into()
            }
        );
        assert_eq!(
            problem("USB0::0x::0x04CE::S::INSTR"),
            ResourceProblem::BadUsbId {
                field: "vendor id",
                text: "0x".into()
            }
        );
        assert_eq!(
            problem("USB0::70000::0x04CE::S::INSTR"),
            ResourceProblem::BadUsbId {
                field: "vendor id",
                text: "70000".into()
            }
        );
        assert_eq!(
            problem("USB0::::0x04CE::S::INSTR"),
            ResourceProblem::EmptyField("vendor id")
        );
        assert_eq!(
            problem("USB0::0x1AB1::0x04CE::::INSTR"),
            ResourceProblem::EmptyField("serial number")
        );
        assert_eq!(
            problem("USB0::0x1AB1::0x04CE::S N::INSTR"),
            ResourceProblem::BadSerialNumber("S N".into())
        );
        assert_eq!(
            problem("USB0::0x1AB1::0x04CE::S::300::INSTR"),
            ResourceProblem::BadInterfaceNumber("300".into())
        );
        assert_eq!(
            problem("USB0::0x1AB1::0x04CE::S::INSTRR"),
            ResourceProblem::BadClass {
                expected: "INSTR",
                found: "INSTRR".into()
            }
        );
        assert_eq!(
            problem("USB0::0x1AB1::0x04CE::S::RAW"),
            ResourceProblem::BadClass {
                expected: "INSTR",
                found: "RAW".into()
            }
        );
        assert_eq!(
            problem("USB0::0x1AB1::0x04CE::S::0::x::INSTR"),
            ResourceProblem::Trailing("x".into())
        );
    }

    #[test]
    fn tcp_forms() {
        let lan = Resource::Tcp {
            board: 0,
            host: Host::Ip("192.168.1.10".parse().unwrap()),
            port: 5025,
        };
        assert_eq!(ok("TCPIP0::192.168.1.10::5025::SOCKET"), lan);
        assert_eq!(ok("TCPIP::192.168.1.10::5025::SOCKET"), lan);
        assert_eq!(ok("tcpip0::192.168.1.10::5025::socket"), lan);
        assert_eq!(lan.to_string(), "TCPIP0::192.168.1.10::5025::SOCKET");
        assert_eq!(
            ok("TCPIP1::scope-3.lab.example::5555::SOCKET"),
            Resource::Tcp {
                board: 1,
                host: Host::Name("scope-3.lab.example".into()),
                port: 5555
            }
        );
        let v6 = ok("TCPIP0::[fe80::1:2]::5025::SOCKET");
        assert_eq!(
            v6,
            Resource::Tcp {
                board: 0,
                host: Host::Ip("fe80::1:2".parse().unwrap()),
                port: 5025
            }
        );
        assert_eq!(v6.to_string(), "TCPIP0::[fe80::1:2]::5025::SOCKET");
        assert_eq!(
            ok("TCPIP0::[::1]::5025::SOCKET"),
            Resource::Tcp {
                board: 0,
                host: Host::Ip("::1".parse().unwrap()),
                port: 5025
            }
        );
    }

    #[test]
    fn vxi11_and_hislip_forms() {
        let vxi = |core_port, device: &str| Resource::Vxi11 {
            board: 0,
            host: Host::Ip("10.0.0.2".parse().unwrap()),
            core_port,
            device: device.into(),
        };
        for text in [
            "TCPIP0::10.0.0.2::INSTR",
            "TCPIP::10.0.0.2::INSTR",
            "TCPIP0::10.0.0.2",
            "TCPIP0::10.0.0.2::inst0::INSTR",
            "tcpip0::10.0.0.2::inst0",
        ] {
            assert_eq!(ok(text), vxi(None, "inst0"), "{text}");
        }
        assert_eq!(
            ok("TCPIP0::10.0.0.2").to_string(),
            "TCPIP0::10.0.0.2::inst0::INSTR"
        );
        assert_eq!(ok("TCPIP0::10.0.0.2::gpib0,5::INSTR"), vxi(None, "gpib0,5"));
        let direct = ok("TCPIP0::10.0.0.2,40111::inst0::INSTR");
        assert_eq!(direct, vxi(Some(40111), "inst0"));
        assert_eq!(direct.to_string(), "TCPIP0::10.0.0.2,40111::inst0::INSTR");
        let hislip = ok("TCPIP0::10.0.0.2::hislip0::INSTR");
        assert_eq!(
            hislip,
            Resource::Hislip {
                board: 0,
                host: Host::Ip("10.0.0.2".parse().unwrap()),
                sub_address: "hislip0".into(),
                port: None
            }
        );
        assert_eq!(hislip.to_string(), "TCPIP0::10.0.0.2::hislip0::INSTR");
        assert_eq!(
            ok("TCPIP0::[::1]::hislip0,4881::INSTR"),
            Resource::Hislip {
                board: 0,
                host: Host::Ip("::1".parse().unwrap()),
                sub_address: "hislip0".into(),
                port: Some(4881)
            }
        );
        assert_eq!(
            ok("TCPIP0::[::1],111::inst0::INSTR").to_string(),
            "TCPIP0::[::1],111::inst0::INSTR"
        );
    }

    #[test]
    fn tcp_malformed() {
        assert_eq!(problem("TCPIP0"), ResourceProblem::Missing("host"));
        assert_eq!(
            problem("TCPIP0::::5025::SOCKET"),
            ResourceProblem::EmptyField("host")
        );
        assert_eq!(
            problem("TCPIP0::10.0.0.2::inst0::SOCKET"),
            ResourceProblem::BadClass {
                expected: "INSTR",
                found: "SOCKET".into()
            }
        );
        assert_eq!(
            problem("TCPIP0::10.0.0.2::hislip0,x::INSTR"),
            ResourceProblem::BadPort("x".into())
        );
        assert_eq!(
            problem("TCPIP0::10.0.0.2,5025::5025::SOCKET"),
            ResourceProblem::PortAfterHost("10.0.0.2,5025".into())
        );
        assert_eq!(
            problem("TCPIP0::10.0.0.2,4880::hislip0::INSTR"),
            ResourceProblem::PortAfterHost("10.0.0.2,4880".into())
        );
        assert_eq!(
            problem("TCPIP0::10.0.0.2::in-st0::INSTR"),
            ResourceProblem::BadLanDeviceName("in-st0".into())
        );
        assert_eq!(
            problem("TCPIP0::10.0.0.2::inst0::INSTR::x"),
            ResourceProblem::Trailing("x".into())
        );
        assert_eq!(
            problem("TCPIP0::10.0.0.2::0::SOCKET"),
            ResourceProblem::BadPort("0".into())
        );
        assert_eq!(
            problem("TCPIP0::10.0.0.2::65536::SOCKET"),
            ResourceProblem::BadPort("65536".into())
        );
        assert_eq!(
            problem("TCPIP0::10.0.0.2::+80::SOCKET"),
            ResourceProblem::BadPort("+80".into())
        );
        assert_eq!(
            problem("TCPIP0::10.0.0.2::5025"),
            ResourceProblem::Missing("resource class SOCKET after the port")
        );
        assert_eq!(
            problem("TCPIP0::10.0.0.2::5025::SOKET"),
            ResourceProblem::BadClass {
                expected: "SOCKET",
                found: "SOKET".into()
            }
        );
        assert_eq!(
            problem("TCPIP0::10.0.0.2::5025::SOCKET::x"),
            ResourceProblem::Trailing("x".into())
        );
        assert_eq!(
            problem("TCPIP0::10.0.0.256::5025::SOCKET"),
            ResourceProblem::BadHost("10.0.0.256".into())
        );
        assert_eq!(
            problem("TCPIP0::[fe80::zz]::5025::SOCKET"),
            ResourceProblem::BadHost("[fe80::zz]".into())
        );
        assert_eq!(
            problem("TCPIP0::[::1::5025::SOCKET"),
            ResourceProblem::BadHost("[::1::5025::SOCKET".into())
        );
        assert_eq!(
            problem("TCPIP0::bad host::5025::SOCKET"),
            ResourceProblem::BadHost("bad host".into())
        );
        assert_eq!(
            problem("TCPIP0::-bad.example::5025::SOCKET"),
            ResourceProblem::BadHost("-bad.example".into())
        );
        assert_eq!(
            problem("TCPIPx::10.0.0.2::5025::SOCKET"),
            ResourceProblem::BadBoard("x".into())
        );
    }

    #[test]
    fn serial_forms() {
        assert_eq!(
            ok("ASRL/dev/ttyACM0::INSTR"),
            Resource::Serial {
                port: "/dev/ttyACM0".into(),
                settings: None
            }
        );
        assert_eq!(
            ok("asrlCOM3::instr"),
            Resource::Serial {
                port: "COM3".into(),
                settings: None
            }
        );
        let with_settings = ok("ASRL/dev/ttyUSB1::115200,7E2,rtscts::INSTR");
        assert_eq!(
            with_settings,
            Resource::Serial {
                port: "/dev/ttyUSB1".into(),
                settings: Some(SerialSettings {
                    baud: 115200,
                    data_bits: 7,
                    parity: Parity::Even,
                    stop_bits: 2,
                    flow: FlowControl::Hardware
                })
            }
        );
        assert_eq!(
            with_settings.to_string(),
            "ASRL/dev/ttyUSB1::115200,7E2,rtscts::INSTR"
        );
        assert_eq!(
            ok("ASRL/dev/ttyACM0::1000000::INSTR"),
            Resource::Serial {
                port: "/dev/ttyACM0".into(),
                settings: Some(SerialSettings {
                    baud: 1_000_000,
                    ..SerialSettings::default()
                })
            }
        );
        // Single colons inside a by-path name are part of the port.
        assert_eq!(
            ok("ASRL/dev/serial/by-path/pci-0000:00:14.0-usb-0:1:1.0::INSTR"),
            Resource::Serial {
                port: "/dev/serial/by-path/pci-0000:00:14.0-usb-0:1:1.0".into(),
                settings: None
            }
        );
    }

    #[test]
    fn serial_malformed() {
        assert_eq!(
            problem("ASRL/dev/ttyACM0"),
            ResourceProblem::Missing("resource class INSTR after the serial port")
        );
        assert_eq!(
            problem("ASRL::INSTR"),
            ResourceProblem::EmptyField("serial port")
        );
        assert_eq!(
            problem("ASRL1::INSTR"),
            ResourceProblem::BareSerialNumber("1".into())
        );
        assert_eq!(
            problem("ASRL/dev/tty ACM0::INSTR"),
            ResourceProblem::BadSerialPort("/dev/tty ACM0".into())
        );
        assert_eq!(
            problem("ASRL/dev/ttyACM0::SOCKET"),
            ResourceProblem::BadClass {
                expected: "INSTR",
                found: "SOCKET".into()
            }
        );
        assert_eq!(
            problem("ASRL/dev/ttyACM0::9600::x::INSTR"),
            ResourceProblem::Trailing("x".into())
        );
        for (settings, why) in [
            ("fast", "baud rate `fast` is not a positive number"),
            ("0", "baud rate `0` is not a positive number"),
            ("", "baud rate `` is not a positive number"),
            (
                "9600,8N",
                "frame `8N` should be three characters: data bits, parity, stop bits, like 8N1",
            ),
            ("9600,9N1", "data bits in `9N1` must be 5 to 8"),
            ("9600,8X1", "parity in `8X1` must be N, E or O"),
            ("9600,8N3", "stop bits in `8N3` must be 1 or 2"),
            (
                "9600,8N1,dtr",
                "flow control `dtr` must be none, rtscts or xonxoff",
            ),
            ("9600,8N1,none,x", "unexpected `x` after the flow control"),
        ] {
            assert_eq!(
                problem(&format!("ASRL/dev/ttyACM0::{settings}::INSTR")),
                ResourceProblem::BadSerialSettings {
                    text: settings.into(),
                    why: why.into()
                },
                "settings `{settings}`"
            );
        }
    }

    #[test]
    fn mock_and_replay_forms() {
        assert_eq!(
            ok("mock::rigol-ds1000z"),
            Resource::Mock {
                name: "rigol-ds1000z".into()
            }
        );
        assert_eq!(ok("MOCK::siglent-sds").to_string(), "mock::siglent-sds");
        assert_eq!(
            ok("replay::captures/plane run 1"),
            Resource::Replay {
                path: "captures/plane run 1".into()
            }
        );
        assert_eq!(problem("mock::"), ResourceProblem::EmptyField("mock name"));
        assert_eq!(
            problem("mock::rigol ds"),
            ResourceProblem::BadMockName("rigol ds".into())
        );
        assert_eq!(
            problem("replay::"),
            ResourceProblem::EmptyField("replay path")
        );
    }

    #[test]
    fn unknown_and_empty() {
        assert_eq!(problem(""), ResourceProblem::Empty);
        assert_eq!(problem("   "), ResourceProblem::Empty);
        assert_eq!(
            problem("GPIB0::12::INSTR"),
            ResourceProblem::UnknownInterface("GPIB0".into())
        );
        assert_eq!(
            problem("/dev/ttyACM0"),
            ResourceProblem::UnknownInterface("/dev/ttyACM0".into())
        );
        let message = parse("USB0::0xZZ::0x04CE::S").unwrap_err().to_string();
        assert!(
            message.contains("`USB0::0xZZ::0x04CE::S`") && message.contains("vendor id `0xZZ`"),
            "{message}"
        );
    }

    fn arb_serial_settings() -> impl Strategy<Value = SerialSettings> {
        (
            1u32..=4_000_000,
            5u8..=8,
            prop_oneof![Just(Parity::None), Just(Parity::Even), Just(Parity::Odd)],
            1u8..=2,
            prop_oneof![
                Just(FlowControl::None),
                Just(FlowControl::Hardware),
                Just(FlowControl::Software)
            ],
        )
            .prop_map(
                |(baud, data_bits, parity, stop_bits, flow)| SerialSettings {
                    baud,
                    data_bits,
                    parity,
                    stop_bits,
                    flow,
                },
            )
    }

    fn arb_host() -> impl Strategy<Value = Host> {
        prop_oneof![
            any::<Ipv4Addr>().prop_map(|ip| Host::Ip(IpAddr::V4(ip))),
            any::<Ipv6Addr>().prop_map(|ip| Host::Ip(IpAddr::V6(ip))),
            "[a-z][a-z0-9-]{0,10}[a-z0-9](\\.[a-z][a-z0-9]{0,8}){0,3}".prop_map(Host::Name),
        ]
    }

    fn arb_resource() -> impl Strategy<Value = Resource> {
        prop_oneof![
            (
                any::<u16>(),
                any::<u16>(),
                any::<u16>(),
                "[!-9;-~]{1,24}",
                proptest::option::of(any::<u8>())
            )
                .prop_map(|(board, vendor_id, product_id, serial, interface)| {
                    Resource::Usb {
                        board,
                        vendor_id,
                        product_id,
                        serial,
                        interface,
                    }
                }),
            (any::<u16>(), arb_host(), 1u16..=u16::MAX)
                .prop_map(|(board, host, port)| Resource::Tcp { board, host, port }),
            (
                any::<u16>(),
                arb_host(),
                proptest::option::of(1u16..=u16::MAX),
                prop_oneof!["inst[0-9]{1,2}", "gpib[0-9],[0-9]{1,2}"]
            )
                .prop_map(|(board, host, core_port, device)| Resource::Vxi11 {
                    board,
                    host,
                    core_port,
                    device
                }),
            (
                any::<u16>(),
                arb_host(),
                "hislip[0-9]{1,2}",
                proptest::option::of(1u16..=u16::MAX)
            )
                .prop_map(|(board, host, sub_address, port)| Resource::Hislip {
                    board,
                    host,
                    sub_address,
                    port
                }),
            (
                prop_oneof!["/dev/tty[A-Za-z]{1,4}[0-9]{1,2}", "COM[0-9]{1,3}"],
                proptest::option::of(arb_serial_settings())
            )
                .prop_map(|(port, settings)| Resource::Serial { port, settings }),
            "[A-Za-z0-9._-]{1,20}".prop_map(|name| Resource::Mock { name }),
            "[A-Za-z0-9_./ -]{0,30}[A-Za-z0-9_]".prop_map(|path| Resource::Replay {
                path: PathBuf::from(path)
            }),
        ]
    }

    proptest! {
        #[test]
        fn display_round_trips(resource in arb_resource()) {
            let text = resource.to_string();
            let back = parse(&text);
            prop_assert_eq!(back, Ok(resource), "display gave `{}`", text);
        }

        #[test]
        fn any_text_parses_or_errors_without_panic(text in "\\PC{0,60}") {
            if let Ok(resource) = parse(&text) {
                prop_assert_eq!(parse(&resource.to_string()), Ok(resource));
            }
        }

        #[test]
        fn resource_like_text_never_panics(
            text in "(USB|TCPIP|ASRL|mock|replay)[0-9]{0,3}(::[\\[\\]0-9a-fA-Fx:./ ]{0,12}){0,6}"
        ) {
            match parse(&text) {
                Ok(resource) => prop_assert_eq!(parse(&resource.to_string()), Ok(resource)),
                Err(err) => prop_assert!(err.to_string().starts_with("resource `")),
            }
        }
    }
}
