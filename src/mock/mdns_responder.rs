//! The mock scope as an LXI instrument on multicast DNS: a DNS-SD responder (RFC 6763 over
//! RFC 6762) that answers PTR queries for the services the mock serves (`_scpi-raw._tcp`, and
//! `_vxi-11._tcp` and `_hislip._tcp` when those are on) with the instance's PTR, SRV, TXT and
//! A records, and `_services._dns-sd._udp.local` with the service types.
//!
//! It answers one-shot queries only, by unicast to the port they came from, echoing their id
//! and question, with TTLs of 10 s (RFC 6762 section 6.7), on a UDP port of its own at the
//! listen address: it joins no multicast group and does not probe or announce, so it never
//! competes with the machine's own responder on 5353 and can be tested on loopback. The mock
//! has no web page, so it does not advertise `_lxi._tcp`.

use super::datagram_server::serve_datagrams;
use crate::device::lan::dns::{
    self, CLASS_IN, FLAG_AUTHORITATIVE, FLAG_RESPONSE, Message, Name, Record, RecordData,
};
use crate::device::lan::dns_sd::{asks_ptr_of, service_name};
use std::io;
use std::net::{Ipv4Addr, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// TTL of every record: RFC 6762 section 6.7 caps answers to one-shot queries at 10 s.
const TTL_S: u32 = 10;
/// The largest query read whole.
const MAX_QUERY_BYTES: usize = 9000;
/// The DNS-SD meta-query for the service types present (RFC 6763 section 9).
pub const SERVICE_TYPES: &str = "_services._dns-sd._udp.local";

/// What the mock advertises.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Advertisement {
    /// The instance label, "tprf mock DS1054Z".
    pub instance: String,
    /// The host name in `local`, "tprf-mock-scope.local".
    pub host: String,
    /// The address its A record gives (an IPv6 listener advertises none).
    pub address: Option<Ipv4Addr>,
    /// Service types (`_scpi-raw._tcp`) and their ports.
    pub services: Vec<(&'static str, u16)>,
}

/// The answer to `query`, or `None` when it asks nothing the mock advertises (a responder
/// stays silent then).
pub fn answer(query: &Message, ad: &Advertisement) -> Option<Message> {
    if query.is_response() {
        return None;
    }
    let host = Name::from_dotted(&ad.host);
    let record = |name: Name, data| Record {
        name,
        class: CLASS_IN,
        ttl: TTL_S,
        data,
    };
    let mut answers = Vec::new();
    let mut additionals = Vec::new();
    for question in &query.questions {
        if asks_ptr_of(question, &Name::from_dotted(SERVICE_TYPES)) {
            for (service, _) in &ad.services {
                answers.push(record(
                    Name::from_dotted(SERVICE_TYPES),
                    RecordData::Ptr(service_name(service)),
                ));
            }
        }
        for (service, port) in &ad.services {
            let service_full = service_name(service);
            if !asks_ptr_of(question, &service_full) {
                continue;
            }
            let instance = service_full.prefixed(ad.instance.as_bytes());
            answers.push(record(service_full, RecordData::Ptr(instance.clone())));
            additionals.push(record(
                instance.clone(),
                RecordData::Srv {
                    priority: 0,
                    weight: 0,
                    port: *port,
                    target: host.clone(),
                },
            ));
            // RFC 6763 section 6.1: every instance has a TXT record, one empty string at least.
            additionals.push(record(instance, RecordData::Txt(vec![Vec::new()])));
        }
    }
    if answers.is_empty() {
        return None;
    }
    if let Some(ip) = ad.address {
        additionals.push(record(host, RecordData::A(ip)));
    }
    Some(Message {
        id: query.id,
        flags: FLAG_RESPONSE | FLAG_AUTHORITATIVE,
        questions: query.questions.clone(),
        answers,
        authorities: Vec::new(),
        additionals,
    })
}

/// Answer queries on `socket` until `stop` is set; a datagram that is not a DNS query is
/// dropped unanswered.
pub fn serve_mdns(socket: UdpSocket, ad: Advertisement, stop: Arc<AtomicBool>) -> io::Result<()> {
    serve_datagrams(socket, MAX_QUERY_BYTES, stop, |datagram| {
        let query = dns::decode(datagram).ok()?;
        dns::encode(&answer(&query, &ad)?).ok()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::device::lan::dns_sd::{instances, query};
    use std::net::IpAddr;

    fn ad() -> Advertisement {
        Advertisement {
            instance: "tprf mock DS1054Z".into(),
            host: "tprf-mock-scope.local".into(),
            address: Some(Ipv4Addr::LOCALHOST),
            services: vec![("_scpi-raw._tcp", 5555), ("_hislip._tcp", 4880)],
        }
    }

    #[test]
    fn a_one_shot_query_gets_the_instances_with_its_id_and_question_echoed() {
        let q = query(0x2A2A);
        let reply = answer(&q, &ad()).unwrap();
        assert_eq!(reply.id, 0x2A2A);
        assert_eq!(reply.questions, q.questions);
        assert!(reply.records().all(|r| r.ttl <= 10));
        // Through the wire and the scanner's reading: the two services, at their ports.
        let bytes = dns::encode(&reply).unwrap();
        let found = instances(&[(
            dns::decode(&bytes).unwrap(),
            IpAddr::V4(Ipv4Addr::LOCALHOST),
        )]);
        let got: Vec<(&str, u16, &str)> = found
            .iter()
            .map(|f| (f.service.as_str(), f.port, f.instance.as_str()))
            .collect();
        assert_eq!(
            got,
            [
                ("_scpi-raw._tcp", 5555, "tprf mock DS1054Z"),
                ("_hislip._tcp", 4880, "tprf mock DS1054Z")
            ]
        );
    }

    #[test]
    fn a_query_for_nothing_it_serves_and_a_response_get_no_answer() {
        let mut q = query(1);
        q.questions
            .retain(|q| q.name.to_string() == "_lxi._tcp.local");
        assert_eq!(answer(&q, &ad()), None);
        let mut response = query(1);
        response.flags = FLAG_RESPONSE;
        assert_eq!(answer(&response, &ad()), None);
        let mut types = query(1);
        types.questions[0].name = Name::from_dotted(SERVICE_TYPES);
        types.questions.truncate(1);
        let reply = answer(&types, &ad()).unwrap();
        assert_eq!(reply.answers.len(), 2);
    }
}
