//! `tprf devices --lan`: the instruments on the network, found the two ways LAN instruments
//! can be: a VXI-11 portmapper broadcast ([`super::portmap_broadcast`]) and a DNS-SD query for
//! the LXI service types over multicast DNS ([`super::dns_sd`]), run side by side; then each
//! one found is asked `*IDN?` through the protocol it was found by (VXI-11, HiSLIP, raw socket).
//!
//! Bounded: the two questions wait `wait` each (together, not one after the other), and the
//! identities are gathered for at most [`IDENTIFY_WAITS`] more waits, whatever the instruments
//! do; one still talking then is listed without its identity (its thread is left to finish on
//! its own, and ends with the process).

use super::dns::{self, Message};
use super::dns_sd::{self, MDNS_GROUP, ServiceInstance};
use super::portmap_broadcast::{self, Vxi11Host};
use super::udp_exchange;
use crate::device::resource;
use crate::device::scpi::ScpiPort;
use crate::device::transport::open::open;
use crate::device::transport::vxi11::client::lookup_core_port;
use crate::device::transport::vxi11::portmap::PORTMAP_PORT;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// How many waits the identities may take after the questions (a VXI-11 link is a portmapper
/// lookup, a link, a write and a read, each bounded by the wait).
pub const IDENTIFY_WAITS: u32 = 3;
/// Instruments asked `*IDN?`; more are listed without it.
pub const MAX_IDENTIFIED: usize = 64;
/// The longest `*IDN?` reply read.
const MAX_IDENTITY_BYTES: usize = 512;

/// Where the questions go and how long answers are waited for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ScanTargets {
    /// The portmappers' address: the limited broadcast and port 111 by default.
    pub portmapper: SocketAddr,
    /// The mDNS group (224.0.0.251:5353) by default.
    pub mdns: SocketAddr,
    pub wait: Duration,
}

impl Default for ScanTargets {
    fn default() -> Self {
        ScanTargets {
            portmapper: SocketAddr::new(IpAddr::V4(Ipv4Addr::BROADCAST), PORTMAP_PORT),
            mdns: MDNS_GROUP,
            wait: Duration::from_secs(1),
        }
    }
}

/// One instrument found on the network.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LanInstrument {
    /// How it was found: `VXI-11 portmapper`, or the DNS-SD service type (`_hislip._tcp`).
    pub found_by: String,
    /// The name it advertises (DNS-SD instance name); none from a portmapper.
    pub name: Option<String>,
    pub address: IpAddr,
    /// The port it answered about: the VXI-11 core channel's, or the advertised service's.
    pub port: u16,
    /// The resource string that opens it; none for a web page (`_lxi._tcp`).
    pub resource: Option<String>,
    /// Its `*IDN?` reply, or why there is none.
    pub identity: Result<String, String>,
}

/// What a scan found, and what could not be asked (a network unreachable, a socket refused).
#[derive(Debug, Clone, Default)]
pub struct LanScan {
    pub instruments: Vec<LanInstrument>,
    pub problems: Vec<String>,
}

/// Ask both questions, then every instrument found for its identity.
pub fn scan(targets: &ScanTargets) -> LanScan {
    let wait = targets.wait.max(Duration::from_millis(10));
    let (portmappers, advertised) = std::thread::scope(|s| {
        let vxi = s.spawn(|| portmap_broadcast::scan(targets.portmapper, wait));
        let mdns = s.spawn(|| browse(targets.mdns, wait));
        (join(vxi), join(mdns))
    });
    let mut out = LanScan::default();
    let mut found: Vec<(LanInstrument, Ask)> = Vec::new();
    match portmappers {
        Ok(hosts) => found.extend(hosts.into_iter().map(|h| from_portmapper(h, targets))),
        Err(e) => out.problems.push(format!(
            "the VXI-11 portmapper question to {} could not be sent: {e}",
            targets.portmapper
        )),
    }
    match advertised {
        Ok(instances) => found.extend(instances.into_iter().map(from_dns_sd)),
        Err(e) => out.problems.push(format!(
            "the mDNS question to {} could not be sent: {e}",
            targets.mdns
        )),
    }
    out.instruments = identify_all(found, wait);
    out
}

fn join<T>(handle: std::thread::ScopedJoinHandle<'_, std::io::Result<T>>) -> std::io::Result<T> {
    handle
        .join()
        .unwrap_or_else(|_| Err(std::io::Error::other("the scan's thread panicked")))
}

/// Send the DNS-SD query to `target` and read the LXI instances the answers advertise.
pub fn browse(target: SocketAddr, wait: Duration) -> std::io::Result<Vec<ServiceInstance>> {
    // A one-shot query's answer echoes the id; a multicast answer has id 0 (RFC 6762 18.1).
    let id = (std::process::id() as u16) | 1;
    let query = dns::encode(&dns_sd::query(id)).map_err(std::io::Error::other)?;
    let answers = udp_exchange::ask(target, &query, wait)?;
    let messages: Vec<(Message, IpAddr)> = answers
        .iter()
        .filter_map(|(bytes, from)| {
            let m = dns::decode(bytes).ok()?;
            (m.id == id || m.id == 0).then_some((m, from.ip()))
        })
        .collect();
    Ok(dns_sd::instances(&messages))
}

/// How an instrument is asked `*IDN?`: at this resource, or after looking its core port up
/// through the portmapper it advertised.
enum Ask {
    Resource(String),
    Vxi11Portmapper { host: IpAddr, portmapper: u16 },
    Nothing(String),
}

fn host_text(ip: IpAddr) -> String {
    match ip {
        IpAddr::V4(ip) => ip.to_string(),
        IpAddr::V6(ip) => format!("[{ip}]"),
    }
}

fn vxi11_resource(host: IpAddr, portmapper: u16, core: u16) -> String {
    // On the well-known portmapper port the short form opens it; elsewhere (a mock) the core
    // port is named so nothing else need be set.
    if portmapper == PORTMAP_PORT {
        format!("TCPIP0::{}::inst0::INSTR", host_text(host))
    } else {
        format!("TCPIP0::{},{core}::inst0::INSTR", host_text(host))
    }
}

fn from_portmapper(host: Vxi11Host, targets: &ScanTargets) -> (LanInstrument, Ask) {
    let resource = vxi11_resource(host.address, targets.portmapper.port(), host.core_port);
    let direct = format!(
        "TCPIP0::{},{}::inst0::INSTR",
        host_text(host.address),
        host.core_port
    );
    (
        LanInstrument {
            found_by: "VXI-11 portmapper".into(),
            name: None,
            address: host.address,
            port: host.core_port,
            resource: Some(resource),
            identity: Err(String::new()),
        },
        Ask::Resource(direct),
    )
}

fn from_dns_sd(instance: ServiceInstance) -> (LanInstrument, Ask) {
    let ask = match instance.service.as_str() {
        "_vxi-11._tcp" if instance.port != 0 => Ask::Vxi11Portmapper {
            host: instance.address,
            portmapper: instance.port,
        },
        _ => match instance.resource() {
            Some(r) => Ask::Resource(r),
            None if instance.service == "_lxi._tcp" => Ask::Nothing(format!(
                "its web page: http://{}:{}/",
                host_text(instance.address),
                instance.port
            )),
            None => Ask::Nothing("advertised without a port (no SRV record came)".into()),
        },
    };
    (
        LanInstrument {
            found_by: instance.service.clone(),
            name: Some(instance.instance.clone()),
            address: instance.address,
            port: instance.port,
            resource: instance.resource(),
            identity: Err(String::new()),
        },
        ask,
    )
}

/// Ask each instrument `*IDN?` on its own thread; gather what comes within the bound.
fn identify_all(found: Vec<(LanInstrument, Ask)>, wait: Duration) -> Vec<LanInstrument> {
    let deadline = Instant::now() + wait * IDENTIFY_WAITS + Duration::from_millis(200);
    let (tx, rx) = mpsc::channel();
    let mut instruments = Vec::with_capacity(found.len());
    for (i, (mut instrument, ask)) in found.into_iter().enumerate() {
        match ask {
            Ask::Nothing(why) => instrument.identity = Err(why),
            _ if i >= MAX_IDENTIFIED => {
                instrument.identity = Err(format!("not asked (more than {MAX_IDENTIFIED} found)"))
            }
            ask => {
                instrument.identity = Err(format!(
                    "no answer to *IDN? within {:.1} s",
                    (wait * IDENTIFY_WAITS).as_secs_f64()
                ));
                let tx = tx.clone();
                std::thread::spawn(move || {
                    let (resource, identity) = ask_identity(ask, wait);
                    let _ = tx.send((i, resource, identity));
                });
            }
        }
        instruments.push(instrument);
    }
    drop(tx);
    while let Ok((i, resource, identity)) =
        rx.recv_timeout(deadline.saturating_duration_since(Instant::now()))
    {
        if let Some(resource) = resource {
            instruments[i].resource = Some(resource);
        }
        instruments[i].identity = identity;
    }
    instruments
}

/// The identity, and for an advertised VXI-11 portmapper the resource found through it.
fn ask_identity(ask: Ask, wait: Duration) -> (Option<String>, Result<String, String>) {
    match ask {
        Ask::Resource(text) => (None, identify(&text, wait)),
        Ask::Vxi11Portmapper { host, portmapper } => {
            let name = format!("TCPIP0::{}::inst0::INSTR", host_text(host));
            match lookup_core_port(&name, &host.to_string(), portmapper, wait) {
                Ok((_, core)) => {
                    let direct = format!("TCPIP0::{},{core}::inst0::INSTR", host_text(host));
                    (
                        Some(vxi11_resource(host, portmapper, core)),
                        identify(&direct, wait),
                    )
                }
                Err(e) => (None, Err(e.to_string())),
            }
        }
        Ask::Nothing(why) => (None, Err(why)),
    }
}

/// Open `resource` and ask `*IDN?`.
pub fn identify(resource: &str, wait: Duration) -> Result<String, String> {
    let parsed = resource::parse(resource).map_err(|e| e.to_string())?;
    let transport = open(&parsed, wait).map_err(|e| e.to_string())?;
    let mut port = ScpiPort::new(transport).with_max_line_bytes(MAX_IDENTITY_BYTES);
    let reply = port.query("*IDN?").map_err(|e| e.to_string())?;
    Ok(reply.trim().to_string())
}
