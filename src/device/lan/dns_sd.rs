//! DNS-SD (RFC 6763) over multicast DNS (RFC 6762) as LXI instruments use it: the service
//! types they advertise (`_lxi._tcp` for the web page, `_vxi-11._tcp`, `_scpi-raw._tcp`,
//! `_hislip._tcp`), the one PTR query that asks for all of them, and what the answers say:
//! each instance's name, host, address and port, and the resource string that opens it. Pure:
//! messages in, instances out.
//!
//! A query sent from a port other than 5353 is a "one-shot" query (RFC 6762 section 5.1), and
//! responders answer it by unicast to the port it came from, echoing its id (section 6.7), so
//! the scanner needs no socket on 5353 (which the machine's own responder may hold).

use super::dns::{CLASS_IN, CLASS_TOP_BIT, Message, Name, Question, RecordData, TYPE_PTR};
use std::net::{IpAddr, Ipv4Addr, SocketAddr};

/// The multicast DNS group and port (RFC 6762 section 3).
pub const MDNS_GROUP: SocketAddr = SocketAddr::new(IpAddr::V4(Ipv4Addr::new(224, 0, 0, 251)), 5353);
/// The domain mDNS names live in.
pub const LOCAL: &str = "local";
/// The service types LXI instruments advertise (LXI Device Specification; the names are in
/// IANA's service name registry).
pub const LXI_SERVICES: [&str; 4] = [
    "_lxi._tcp",
    "_vxi-11._tcp",
    "_scpi-raw._tcp",
    "_hislip._tcp",
];
/// The port a HiSLIP resource without a port means (IVI-6.1), and VXI-11's portmapper's.
const HISLIP_PORT: u16 = 4880;
const PORTMAPPER_PORT: u16 = 111;

/// `_lxi._tcp` as the full name `_lxi._tcp.local`.
pub fn service_name(service: &str) -> Name {
    Name::from_dotted(&format!("{service}.{LOCAL}"))
}

/// One query asking for the PTR records of every LXI service type (one message, four
/// questions), with id `id` (a one-shot query's answer echoes it).
pub fn query(id: u16) -> Message {
    Message {
        id,
        flags: 0,
        questions: LXI_SERVICES
            .iter()
            .map(|s| Question {
                name: service_name(s),
                qtype: TYPE_PTR,
                qclass: CLASS_IN,
            })
            .collect(),
        ..Message::default()
    }
}

/// One advertised service instance.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceInstance {
    /// The service type, `_hislip._tcp`.
    pub service: String,
    /// The instance's own label, what the instrument calls itself ("RIGOL DS1104Z ...").
    pub instance: String,
    /// The host name its SRV record names (empty when no SRV came).
    pub host: String,
    /// Its address: the host's A record, else the address the answer came from.
    pub address: IpAddr,
    /// Its port (SRV); 0 when no SRV came.
    pub port: u16,
}

impl ServiceInstance {
    /// The resource string that opens it, for the SCPI services: raw socket, HiSLIP, and
    /// VXI-11 when the portmapper is on its well-known port (else the scanner looks the core
    /// port up and names it). `_lxi._tcp` is a web page, not a resource.
    pub fn resource(&self) -> Option<String> {
        let host = match self.address {
            IpAddr::V4(ip) => ip.to_string(),
            IpAddr::V6(ip) => format!("[{ip}]"),
        };
        match self.service.as_str() {
            "_scpi-raw._tcp" if self.port != 0 => {
                Some(format!("TCPIP0::{host}::{}::SOCKET", self.port))
            }
            "_hislip._tcp" if self.port == HISLIP_PORT => {
                Some(format!("TCPIP0::{host}::hislip0::INSTR"))
            }
            "_hislip._tcp" if self.port != 0 => {
                Some(format!("TCPIP0::{host}::hislip0,{}::INSTR", self.port))
            }
            "_vxi-11._tcp" if self.port == PORTMAPPER_PORT => {
                Some(format!("TCPIP0::{host}::inst0::INSTR"))
            }
            _ => None,
        }
    }
}

/// The instances the answers (each with the address it came from) advertise for the LXI
/// service types, each once, in the order first seen. A PTR whose instance has no SRV in the
/// same answer is still listed (port 0), so an instrument that answers only in part is seen.
pub fn instances(answers: &[(Message, IpAddr)]) -> Vec<ServiceInstance> {
    let services: Vec<(Name, &str)> = LXI_SERVICES.iter().map(|s| (service_name(s), *s)).collect();
    let mut found: Vec<ServiceInstance> = Vec::new();
    for (message, from) in answers {
        if !message.is_response() {
            continue;
        }
        for record in message.records() {
            let RecordData::Ptr(instance_name) = &record.data else {
                continue;
            };
            let Some((service_full, service)) =
                services.iter().find(|(name, _)| name.same_as(&record.name))
            else {
                continue;
            };
            let Some(label) = instance_name.label_before(service_full) else {
                continue;
            };
            let srv = message.records().find_map(|r| match &r.data {
                RecordData::Srv { port, target, .. } if r.name.same_as(instance_name) => {
                    Some((*port, target.clone()))
                }
                _ => None,
            });
            let (port, host) = srv.unwrap_or((0, Name::default()));
            let address = message
                .records()
                .find_map(|r| match r.data {
                    RecordData::A(ip) if !host.0.is_empty() && r.name.same_as(&host) => {
                        Some(IpAddr::V4(ip))
                    }
                    _ => None,
                })
                .unwrap_or(*from);
            let entry = ServiceInstance {
                service: service.to_string(),
                instance: String::from_utf8_lossy(label).into_owned(),
                host: host.to_string(),
                address,
                port,
            };
            if !found.iter().any(|f| {
                f.service == entry.service
                    && f.instance == entry.instance
                    && f.address == entry.address
            }) {
                found.push(entry);
            }
        }
    }
    found
}

/// Whether a question asks for `name`'s PTR records (any class bit for unicast answers).
pub fn asks_ptr_of(question: &Question, name: &Name) -> bool {
    question.qtype == TYPE_PTR
        && question.qclass & !CLASS_TOP_BIT == CLASS_IN
        && question.name.same_as(name)
}

#[cfg(test)]
mod tests {
    use super::super::dns::{self, FLAG_AUTHORITATIVE, FLAG_RESPONSE, Record};
    use super::*;

    fn record(name: Name, data: RecordData) -> Record {
        Record {
            name,
            class: CLASS_IN | CLASS_TOP_BIT,
            ttl: 120,
            data,
        }
    }

    #[test]
    fn the_query_asks_for_the_four_lxi_service_types() {
        let bytes = dns::encode(&query(7)).unwrap();
        let back = dns::decode(&bytes).unwrap();
        let names: Vec<String> = back.questions.iter().map(|q| q.name.to_string()).collect();
        assert_eq!(
            names,
            [
                "_lxi._tcp.local",
                "_vxi-11._tcp.local",
                "_scpi-raw._tcp.local",
                "_hislip._tcp.local"
            ]
        );
        assert!(
            back.questions
                .iter()
                .all(|q| q.qtype == 12 && q.qclass == 1)
        );
        assert_eq!((back.id, back.flags), (7, 0));
    }

    #[test]
    fn answers_give_instances_with_their_address_port_and_resource() {
        let instance = service_name("_hislip._tcp").prefixed(b"RIGOL DS1104Z");
        let web = service_name("_lxi._tcp").prefixed(b"RIGOL DS1104Z");
        let host = Name::from_dotted("ds1104z.local");
        let answer = Message {
            id: 0,
            flags: FLAG_RESPONSE | FLAG_AUTHORITATIVE,
            answers: vec![
                record(
                    service_name("_hislip._tcp"),
                    RecordData::Ptr(instance.clone()),
                ),
                record(service_name("_lxi._tcp"), RecordData::Ptr(web)),
                // Not an LXI type: ignored.
                record(
                    service_name("_http._tcp"),
                    RecordData::Ptr(service_name("_http._tcp").prefixed(b"x")),
                ),
            ],
            additionals: vec![
                record(
                    instance,
                    RecordData::Srv {
                        priority: 0,
                        weight: 0,
                        port: 4880,
                        target: host.clone(),
                    },
                ),
                record(host, RecordData::A(Ipv4Addr::new(192, 168, 1, 40))),
            ],
            ..Message::default()
        };
        let from = IpAddr::V4(Ipv4Addr::new(192, 168, 1, 40));
        // The same answer twice (two one-shot replies) lists each instance once.
        let found = instances(&[(answer.clone(), from), (answer, from)]);
        assert_eq!(found.len(), 2, "{found:?}");
        assert_eq!(found[0].service, "_hislip._tcp");
        assert_eq!(found[0].instance, "RIGOL DS1104Z");
        assert_eq!(found[0].host, "ds1104z.local");
        assert_eq!(found[0].port, 4880);
        assert_eq!(
            found[0].resource().as_deref(),
            Some("TCPIP0::192.168.1.40::hislip0::INSTR")
        );
        // The web page's PTR came without an SRV: listed, port 0, no resource.
        assert_eq!((found[1].service.as_str(), found[1].port), ("_lxi._tcp", 0));
        assert_eq!(found[1].resource(), None);
        // A query (not a response) is not an answer.
        assert!(instances(&[(query(1), from)]).is_empty());
    }
}
