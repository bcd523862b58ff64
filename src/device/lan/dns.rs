//! DNS messages (RFC 1035) as multicast DNS and DNS-SD use them (RFC 6762, RFC 6763): the
//! 12-byte header, questions, and resource records with the data of the types service discovery
//! answers with (PTR, SRV, TXT, A, AAAA; any other kept as bytes). Pure: bytes in, values out.
//!
//! Decoding trusts nothing: every length is checked against what is left, a compressed name
//! may only point backwards (so pointers cannot loop), a name is at most 255 bytes and a label
//! 63 (RFC 1035 section 2.3.4), and the header's counts are never used to size anything (a
//! header claiming 65535 answers in a short packet fails when the bytes run out). Encoding
//! writes names whole, without compression.

use std::net::{Ipv4Addr, Ipv6Addr};

/// Record types (RFC 1035 section 3.2.2; AAAA RFC 3596; SRV RFC 2782).
pub const TYPE_A: u16 = 1;
pub const TYPE_PTR: u16 = 12;
pub const TYPE_TXT: u16 = 16;
pub const TYPE_AAAA: u16 = 28;
pub const TYPE_SRV: u16 = 33;
/// The Internet class.
pub const CLASS_IN: u16 = 1;
/// mDNS uses the top bit of a question's class to ask for a unicast answer, and of a record's
/// class to say "flush your cache" (RFC 6762 sections 5.4 and 10.2); the class is the rest.
pub const CLASS_TOP_BIT: u16 = 0x8000;
/// The header's flag bits: QR (a response) and AA (authoritative answer).
pub const FLAG_RESPONSE: u16 = 0x8000;
pub const FLAG_AUTHORITATIVE: u16 = 0x0400;

/// The longest name in wire form, length bytes and the root's zero included.
pub const MAX_NAME_BYTES: usize = 255;
pub const MAX_LABEL_BYTES: usize = 63;
const HEADER_BYTES: usize = 12;

/// Why bytes are not a DNS message, or a message cannot be written.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DnsError {
    #[error("the {field} at byte {at} needs {needed} bytes, only {left} are left")]
    Short {
        field: &'static str,
        at: usize,
        needed: usize,
        left: usize,
    },
    #[error("a name at byte {at} is longer than 255 bytes")]
    NameTooLong { at: usize },
    #[error("a label of {len} bytes (at most 63)")]
    LabelTooLong { len: usize },
    #[error("a compression pointer at byte {at} points to {to}, not before itself")]
    ForwardPointer { at: usize, to: usize },
    #[error(
        "a label at byte {at} starts with 0x{byte:02x} (the extended label types are not DNS-SD's)"
    )]
    BadLabel { at: usize, byte: u8 },
    #[error("the {kind} record's data is {len} bytes, its fields take {used}")]
    DataLength {
        kind: &'static str,
        len: usize,
        used: usize,
    },
    #[error("a TXT string of {len} bytes (at most 255)")]
    TxtTooLong { len: usize },
    #[error("a record's data of {len} bytes (at most 65535)")]
    DataTooLong { len: usize },
    #[error("{count} {section} (at most 65535)")]
    TooMany { section: &'static str, count: usize },
}

/// A domain name as its labels, each the bytes sent (DNS-SD instance names are UTF-8 and may
/// hold spaces and dots inside a label), the root left implicit.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default)]
pub struct Name(pub Vec<Vec<u8>>);

impl Name {
    /// `a.b.c` split at its dots (no escapes: for the fixed names this side asks about).
    pub fn from_dotted(text: &str) -> Name {
        Name(
            text.trim_end_matches('.')
                .split('.')
                .filter(|l| !l.is_empty())
                .map(|l| l.as_bytes().to_vec())
                .collect(),
        )
    }

    /// The name with `label` in front.
    pub fn prefixed(&self, label: &[u8]) -> Name {
        let mut labels = vec![label.to_vec()];
        labels.extend(self.0.iter().cloned());
        Name(labels)
    }

    /// Equal ignoring ASCII case, as DNS compares names (RFC 4343).
    pub fn same_as(&self, other: &Name) -> bool {
        self.0.len() == other.0.len()
            && self
                .0
                .iter()
                .zip(&other.0)
                .all(|(a, b)| a.eq_ignore_ascii_case(b))
    }

    /// Whether `self` is `label.suffix` for some one label: the label if so.
    pub fn label_before(&self, suffix: &Name) -> Option<&[u8]> {
        let (first, rest) = self.0.split_first()?;
        Name(rest.to_vec())
            .same_as(suffix)
            .then_some(first.as_slice())
    }

    /// Bytes the name takes in wire form.
    fn wire_len(&self) -> usize {
        self.0.iter().map(|l| l.len() + 1).sum::<usize>() + 1
    }
}

impl std::fmt::Display for Name {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (i, label) in self.0.iter().enumerate() {
            if i > 0 {
                f.write_str(".")?;
            }
            f.write_str(&String::from_utf8_lossy(label))?;
        }
        Ok(())
    }
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Question {
    pub name: Name,
    pub qtype: u16,
    /// With mDNS's unicast-response bit, when set.
    pub qclass: u16,
}

/// A record's data, read for the types service discovery uses.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RecordData {
    Ptr(Name),
    Srv {
        priority: u16,
        weight: u16,
        port: u16,
        target: Name,
    },
    /// The character strings, each up to 255 bytes.
    Txt(Vec<Vec<u8>>),
    A(Ipv4Addr),
    Aaaa(Ipv6Addr),
    /// Any other type, its data as sent.
    Other {
        rtype: u16,
        data: Vec<u8>,
    },
}

impl RecordData {
    pub fn rtype(&self) -> u16 {
        match self {
            RecordData::Ptr(_) => TYPE_PTR,
            RecordData::Srv { .. } => TYPE_SRV,
            RecordData::Txt(_) => TYPE_TXT,
            RecordData::A(_) => TYPE_A,
            RecordData::Aaaa(_) => TYPE_AAAA,
            RecordData::Other { rtype, .. } => *rtype,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Record {
    pub name: Name,
    /// With mDNS's cache-flush bit, when set.
    pub class: u16,
    pub ttl: u32,
    pub data: RecordData,
}

/// A whole message.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Message {
    pub id: u16,
    pub flags: u16,
    pub questions: Vec<Question>,
    pub answers: Vec<Record>,
    pub authorities: Vec<Record>,
    pub additionals: Vec<Record>,
}

impl Message {
    pub fn is_response(&self) -> bool {
        self.flags & FLAG_RESPONSE != 0
    }

    /// Every record of the answer, authority and additional sections.
    pub fn records(&self) -> impl Iterator<Item = &Record> {
        self.answers
            .iter()
            .chain(&self.authorities)
            .chain(&self.additionals)
    }
}

// ---- encoding ----

fn put_u16(out: &mut Vec<u8>, v: u16) {
    out.extend_from_slice(&v.to_be_bytes());
}

fn put_name(out: &mut Vec<u8>, name: &Name) -> Result<(), DnsError> {
    if name.wire_len() > MAX_NAME_BYTES {
        return Err(DnsError::NameTooLong { at: out.len() });
    }
    for label in &name.0 {
        if label.is_empty() || label.len() > MAX_LABEL_BYTES {
            return Err(DnsError::LabelTooLong { len: label.len() });
        }
        out.push(label.len() as u8);
        out.extend_from_slice(label);
    }
    out.push(0);
    Ok(())
}

fn count(section: &'static str, n: usize) -> Result<u16, DnsError> {
    u16::try_from(n).map_err(|_| DnsError::TooMany { section, count: n })
}

fn put_record(out: &mut Vec<u8>, record: &Record) -> Result<(), DnsError> {
    put_name(out, &record.name)?;
    put_u16(out, record.data.rtype());
    put_u16(out, record.class);
    out.extend_from_slice(&record.ttl.to_be_bytes());
    let mut data = Vec::new();
    match &record.data {
        RecordData::Ptr(name) => put_name(&mut data, name)?,
        RecordData::Srv {
            priority,
            weight,
            port,
            target,
        } => {
            put_u16(&mut data, *priority);
            put_u16(&mut data, *weight);
            put_u16(&mut data, *port);
            put_name(&mut data, target)?;
        }
        RecordData::Txt(strings) => {
            for s in strings {
                let len =
                    u8::try_from(s.len()).map_err(|_| DnsError::TxtTooLong { len: s.len() })?;
                data.push(len);
                data.extend_from_slice(s);
            }
        }
        RecordData::A(ip) => data.extend_from_slice(&ip.octets()),
        RecordData::Aaaa(ip) => data.extend_from_slice(&ip.octets()),
        RecordData::Other { data: bytes, .. } => data.extend_from_slice(bytes),
    }
    let len = u16::try_from(data.len()).map_err(|_| DnsError::DataTooLong { len: data.len() })?;
    put_u16(out, len);
    out.extend_from_slice(&data);
    Ok(())
}

/// The message in wire form.
pub fn encode(message: &Message) -> Result<Vec<u8>, DnsError> {
    let mut out = Vec::with_capacity(512);
    put_u16(&mut out, message.id);
    put_u16(&mut out, message.flags);
    put_u16(&mut out, count("questions", message.questions.len())?);
    put_u16(&mut out, count("answers", message.answers.len())?);
    put_u16(
        &mut out,
        count("authority records", message.authorities.len())?,
    );
    put_u16(
        &mut out,
        count("additional records", message.additionals.len())?,
    );
    for q in &message.questions {
        put_name(&mut out, &q.name)?;
        put_u16(&mut out, q.qtype);
        put_u16(&mut out, q.qclass);
    }
    for r in message
        .answers
        .iter()
        .chain(&message.authorities)
        .chain(&message.additionals)
    {
        put_record(&mut out, r)?;
    }
    Ok(out)
}

// ---- decoding ----

/// Reads a message front to back; names may point anywhere before themselves.
struct Reader<'a> {
    packet: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, field: &'static str, n: usize) -> Result<&'a [u8], DnsError> {
        let left = self.packet.len() - self.at;
        if left < n {
            return Err(DnsError::Short {
                field,
                at: self.at,
                needed: n,
                left,
            });
        }
        let bytes = &self.packet[self.at..self.at + n];
        self.at += n;
        Ok(bytes)
    }

    fn u16(&mut self, field: &'static str) -> Result<u16, DnsError> {
        let b = self.take(field, 2)?;
        Ok(u16::from_be_bytes([b[0], b[1]]))
    }

    fn u32(&mut self, field: &'static str) -> Result<u32, DnsError> {
        let b = self.take(field, 4)?;
        Ok(u32::from_be_bytes([b[0], b[1], b[2], b[3]]))
    }

    /// A name at the current position, following compression pointers (RFC 1035 section
    /// 4.1.4); the position moves past the name as it appears here (its first pointer).
    fn name(&mut self) -> Result<Name, DnsError> {
        let start = self.at;
        let mut labels = Vec::new();
        let mut wire_len = 1;
        // Where reading goes on after the name: set at the first pointer followed.
        let mut resume = None;
        let mut at = self.at;
        // The lowest byte a pointer may point to next: strictly before every label start read
        // so far, so each jump goes backwards and the walk ends.
        let mut limit = at;
        loop {
            let Some(&len) = self.packet.get(at) else {
                return Err(DnsError::Short {
                    field: "name",
                    at,
                    needed: 1,
                    left: 0,
                });
            };
            match len {
                0 => {
                    at += 1;
                    break;
                }
                1..=63 => {
                    let len = usize::from(len);
                    let Some(label) = self.packet.get(at + 1..at + 1 + len) else {
                        return Err(DnsError::Short {
                            field: "label",
                            at: at + 1,
                            needed: len,
                            left: self.packet.len().saturating_sub(at + 1),
                        });
                    };
                    wire_len += len + 1;
                    if wire_len > MAX_NAME_BYTES {
                        return Err(DnsError::NameTooLong { at: start });
                    }
                    labels.push(label.to_vec());
                    at += 1 + len;
                }
                0xC0..=0xFF => {
                    let Some(&low) = self.packet.get(at + 1) else {
                        return Err(DnsError::Short {
                            field: "compression pointer",
                            at,
                            needed: 2,
                            left: 1,
                        });
                    };
                    let to = (usize::from(len & 0x3F) << 8) | usize::from(low);
                    if to >= limit {
                        return Err(DnsError::ForwardPointer { at, to });
                    }
                    resume.get_or_insert(at + 2);
                    limit = to;
                    at = to;
                }
                byte => return Err(DnsError::BadLabel { at, byte }),
            }
        }
        self.at = resume.unwrap_or(at);
        Ok(Name(labels))
    }

    fn question(&mut self) -> Result<Question, DnsError> {
        Ok(Question {
            name: self.name()?,
            qtype: self.u16("question type")?,
            qclass: self.u16("question class")?,
        })
    }

    fn record(&mut self) -> Result<Record, DnsError> {
        let name = self.name()?;
        let rtype = self.u16("record type")?;
        let class = self.u16("record class")?;
        let ttl = self.u32("record TTL")?;
        let len = usize::from(self.u16("record data length")?);
        let data_start = self.at;
        // Checked whole first, so the data's own reads cannot run past the record.
        self.take("record data", len)?;
        let end = data_start + len;
        let mut data = Reader {
            packet: &self.packet[..end],
            at: data_start,
        };
        let fits = |kind: &'static str, used: usize| {
            if used == len {
                Ok(())
            } else {
                Err(DnsError::DataLength { kind, len, used })
            }
        };
        let value = match rtype {
            TYPE_PTR => {
                let target = data.name()?;
                fits("PTR", data.at - data_start)?;
                RecordData::Ptr(target)
            }
            TYPE_SRV => {
                let priority = data.u16("SRV priority")?;
                let weight = data.u16("SRV weight")?;
                let port = data.u16("SRV port")?;
                let target = data.name()?;
                fits("SRV", data.at - data_start)?;
                RecordData::Srv {
                    priority,
                    weight,
                    port,
                    target,
                }
            }
            TYPE_TXT => {
                let mut strings = Vec::new();
                while data.at < end {
                    let n = usize::from(data.take("TXT length", 1)?[0]);
                    strings.push(data.take("TXT string", n)?.to_vec());
                }
                RecordData::Txt(strings)
            }
            TYPE_A => {
                fits("A", 4)?;
                let b = data.take("A address", 4)?;
                RecordData::A(Ipv4Addr::new(b[0], b[1], b[2], b[3]))
            }
            TYPE_AAAA => {
                let mut octets = [0u8; 16];
                fits("AAAA", 16)?;
                octets.copy_from_slice(data.take("AAAA address", 16)?);
                RecordData::Aaaa(Ipv6Addr::from(octets))
            }
            rtype => RecordData::Other {
                rtype,
                data: self.packet[data_start..end].to_vec(),
            },
        };
        Ok(Record {
            name,
            class,
            ttl,
            data: value,
        })
    }
}

/// Read a whole message. Bytes after the last record announced are ignored.
pub fn decode(packet: &[u8]) -> Result<Message, DnsError> {
    let mut r = Reader { packet, at: 0 };
    r.take("header", HEADER_BYTES)?;
    r.at = 0;
    let id = r.u16("id")?;
    let flags = r.u16("flags")?;
    let counts = [
        r.u16("question count")?,
        r.u16("answer count")?,
        r.u16("authority count")?,
        r.u16("additional count")?,
    ];
    let mut message = Message {
        id,
        flags,
        ..Message::default()
    };
    for _ in 0..counts[0] {
        message.questions.push(r.question()?);
    }
    for (section, n) in [
        (&mut message.answers, counts[1]),
        (&mut message.authorities, counts[2]),
        (&mut message.additionals, counts[3]),
    ] {
        for _ in 0..n {
            section.push(r.record()?);
        }
    }
    Ok(message)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn a_ptr_query_has_the_rfc_1035_layout() {
        let query = Message {
            id: 0x1234,
            questions: vec![Question {
                name: Name::from_dotted("_lxi._tcp.local"),
                qtype: TYPE_PTR,
                qclass: CLASS_IN,
            }],
            ..Message::default()
        };
        let bytes = encode(&query).unwrap();
        let mut expected = vec![0x12, 0x34, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0];
        expected.extend_from_slice(b"\x04_lxi\x04_tcp\x05local\x00");
        expected.extend_from_slice(&[0, 12, 0, 1]);
        assert_eq!(bytes, expected);
        assert_eq!(decode(&bytes), Ok(query));
    }

    #[test]
    fn compressed_names_are_followed_backwards_only() {
        // A response whose PTR answer points back at the question's name, and an SRV whose
        // target is "scope" + a pointer to "local" inside the question.
        let mut p = vec![0, 0, 0x84, 0, 0, 1, 0, 2, 0, 0, 0, 0];
        p.extend_from_slice(b"\x04_lxi\x04_tcp\x05local\x00\x00\x0c\x00\x01"); // name at 12
        p.extend_from_slice(&[0xC0, 12, 0, 12, 0, 1, 0, 0, 0, 120, 0, 5]);
        p.extend_from_slice(b"\x02s1\xC0\x0c"); // "s1._lxi._tcp.local"
        // The SRV's owner points at "s1" (byte 45); its target is "scope" and a pointer to
        // "local" (byte 12 + 5 + 5).
        p.extend_from_slice(&[0xC0, 45, 0, 33, 0x80, 1, 0, 0, 0, 120, 0, 14]);
        p.extend_from_slice(&[0, 0, 0, 0, 0x13, 0x88]);
        p.extend_from_slice(b"\x05scope\xC0\x16");
        let m = decode(&p).unwrap();
        assert_eq!(
            m.answers[0].data,
            RecordData::Ptr(Name::from_dotted("s1._lxi._tcp.local"))
        );
        assert_eq!(
            m.answers[1].data,
            RecordData::Srv {
                priority: 0,
                weight: 0,
                port: 5000,
                target: Name::from_dotted("scope.local"),
            }
        );
        assert_eq!(m.answers[1].name, Name::from_dotted("s1._lxi._tcp.local"));
        assert_eq!(m.answers[1].class & !CLASS_TOP_BIT, CLASS_IN);
        // A pointer to itself, or forwards, is refused (no loop).
        let mut looped = vec![0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0xC0, 12, 0, 1, 0, 1];
        assert!(matches!(
            decode(&looped),
            Err(DnsError::ForwardPointer { .. })
        ));
        looped[13] = 14;
        assert!(matches!(
            decode(&looped),
            Err(DnsError::ForwardPointer { .. })
        ));
    }

    #[test]
    fn counts_beyond_the_packet_fail_without_allocating_them() {
        let p = [
            0, 0, 0x84, 0, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF,
        ];
        assert!(matches!(decode(&p), Err(DnsError::Short { .. })));
        assert!(matches!(decode(&p[..5]), Err(DnsError::Short { .. })));
    }

    fn arb_name() -> impl Strategy<Value = Name> {
        proptest::collection::vec(proptest::collection::vec(any::<u8>(), 1..20), 0..5)
            .prop_map(Name)
    }

    fn arb_data() -> impl Strategy<Value = RecordData> {
        prop_oneof![
            arb_name().prop_map(RecordData::Ptr),
            (any::<u16>(), any::<u16>(), any::<u16>(), arb_name()).prop_map(
                |(priority, weight, port, target)| RecordData::Srv {
                    priority,
                    weight,
                    port,
                    target
                }
            ),
            proptest::collection::vec(proptest::collection::vec(any::<u8>(), 0..30), 0..4)
                .prop_map(RecordData::Txt),
            any::<[u8; 4]>().prop_map(|b| RecordData::A(Ipv4Addr::from(b))),
            any::<[u8; 16]>().prop_map(|b| RecordData::Aaaa(Ipv6Addr::from(b))),
            (256u16..1000, proptest::collection::vec(any::<u8>(), 0..20))
                .prop_map(|(rtype, data)| RecordData::Other { rtype, data }),
        ]
    }

    fn arb_record() -> impl Strategy<Value = Record> {
        (arb_name(), any::<u16>(), any::<u32>(), arb_data()).prop_map(|(name, class, ttl, data)| {
            Record {
                name,
                class,
                ttl,
                data,
            }
        })
    }

    proptest! {
        #[test]
        fn messages_round_trip(id in any::<u16>(), flags in any::<u16>(),
                               names in proptest::collection::vec(arb_name(), 0..3),
                               answers in proptest::collection::vec(arb_record(), 0..4),
                               additionals in proptest::collection::vec(arb_record(), 0..3)) {
            let message = Message {
                id,
                flags,
                questions: names.into_iter().map(|name| Question { name, qtype: TYPE_PTR, qclass: CLASS_IN }).collect(),
                answers,
                authorities: Vec::new(),
                additionals,
            };
            let bytes = encode(&message).unwrap();
            prop_assert_eq!(decode(&bytes), Ok(message));
        }

        #[test]
        fn any_bytes_decode_or_fail_without_panic(bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
            if let Ok(m) = decode(&bytes) {
                // What decodes writes back to bytes that decode to the same (names whole now).
                if let Ok(again) = encode(&m) {
                    prop_assert_eq!(decode(&again), Ok(m));
                }
            }
        }
    }
}
