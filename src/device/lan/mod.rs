//! Instruments on the network, found without being named: the DNS message codec ([`dns`]) and
//! DNS-SD's view of it ([`dns_sd`]), the VXI-11 portmapper broadcast ([`portmap_broadcast`]),
//! one UDP question with its answers ([`udp_exchange`]), and the scan that runs both and asks
//! each instrument found for its identity ([`scan`]). The codecs are pure and fuzzed.

pub mod dns;
pub mod dns_sd;
pub mod portmap_broadcast;
pub mod scan;
pub mod udp_exchange;
