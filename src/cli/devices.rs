//! `tprf devices`: list the instruments this machine can reach (USB test instruments, serial
//! ports, raw SCPI sockets answering on loopback such as a running `tprf mock-scope`, the
//! built-in simulated scopes) with the resource strings that open them; with `--lan`, the
//! instruments on the network too (a VXI-11 portmapper broadcast and a DNS-SD query,
//! `tprf::device::lan`).

use anyhow::Result;
use clap::Args;
use std::io::Write;
use tprf::device::lan::scan::{self as lan_scan, ScanTargets};
use tprf::device::transport::usbtmc::nusb_backend::known_vendor;
use tprf::device::{discovery, local_scopes};
use tprf::mock::MOCK_DEVICES;

#[derive(Args)]
pub struct DevicesArgs {
    /// Print the list as JSON.
    #[arg(long)]
    json: bool,
    /// Also ask `*IDN?` on this loopback port (as well as the ports the supported scopes ship
    /// with: 4000, 5025, 5555); repeatable.
    #[arg(long, value_name = "PORT")]
    probe_port: Vec<u16>,
    /// Also scan the network: a VXI-11 portmapper question (UDP) to this address (default the
    /// limited broadcast, 255.255.255.255, which stays on this machine's own subnet; a host or
    /// a subnet's broadcast address also works) and a DNS-SD question for the LXI service types
    /// (`_lxi._tcp`, `_vxi-11._tcp`, `_scpi-raw._tcp`, `_hislip._tcp`) to --lan-mdns; each
    /// instrument found is asked `*IDN?`.
    #[arg(long, value_name = "ADDRESS", num_args = 0..=1,
          default_missing_value = "255.255.255.255")]
    lan: Option<std::net::IpAddr>,
    /// --lan: the portmappers' UDP port (real instruments: 111).
    #[arg(long, value_name = "PORT", default_value_t = 111, requires = "lan")]
    lan_portmapper_port: u16,
    /// --lan: where the DNS-SD question goes (the mDNS group by default; a mock's responder
    /// answers on a port of its own).
    #[arg(
        long,
        value_name = "ADDRESS:PORT",
        default_value = "224.0.0.251:5353",
        requires = "lan"
    )]
    lan_mdns: std::net::SocketAddr,
    /// --lan: seconds to wait for answers to the questions; the scan takes at most about
    /// four times this (the identities are asked after).
    #[arg(long, value_name = "SECONDS", default_value_t = 1.0, requires = "lan",
          value_parser = parse_lan_timeout)]
    lan_timeout: f64,
}

fn parse_lan_timeout(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(s) if s.is_finite() && (0.01..=60.0).contains(&s) => Ok(s),
        _ => Err(format!("{text:?}: give seconds from 0.01 to 60")),
    }
}

pub fn run(args: DevicesArgs) -> Result<()> {
    let found = discovery::discover();
    let mut ports = local_scopes::default_ports();
    ports.extend(&args.probe_port);
    let local = local_scopes::probe(&ports);
    let lan = args.lan.map(|address| {
        let targets = ScanTargets {
            portmapper: std::net::SocketAddr::new(address, args.lan_portmapper_port),
            mdns: args.lan_mdns,
            wait: std::time::Duration::from_secs_f64(args.lan_timeout),
        };
        (targets, lan_scan::scan(&targets))
    });
    let mut out = super::stdout::stdout();
    if args.json {
        let mut doc = as_json(&found);
        if let Some((_, lan)) = &lan {
            doc["lan"] = lan_json(lan);
        }
        doc["local_scpi_sockets"] = serde_json::json!(
            local
                .iter()
                .map(|s| serde_json::json!({"resource": s.resource(), "identity": s.identity}))
                .collect::<Vec<_>>()
        );
        writeln!(out, "{}", serde_json::to_string_pretty(&doc)?)?;
        return Ok(());
    }

    writeln!(out, "USB instruments:")?;
    match &found.usb {
        Err(why) => writeln!(
            out,
            "  no USB instruments found (USB cannot be listed here: {why})"
        )?,
        Ok(list) if list.is_empty() => writeln!(out, "  no USB instruments found")?,
        Ok(list) => {
            for device in list {
                let maker = known_vendor(device.vendor_id)
                    .map(str::to_string)
                    .or(device.manufacturer.clone())
                    .unwrap_or_else(|| "unknown maker".into());
                let model = device.product.clone().unwrap_or_default();
                match device.resource() {
                    Some(resource) => writeln!(out, "  {resource}  {maker} {model}")?,
                    None => writeln!(
                        out,
                        "  {:04x}:{:04x}  {maker} {model}",
                        device.vendor_id, device.product_id
                    )?,
                }
                if let Err(advice) = &device.access {
                    writeln!(out, "      present but not accessible: {advice}")?;
                } else if device.usbtmc_interfaces.is_empty() {
                    writeln!(
                        out,
                        "      no USBTMC interface: switch the instrument's USB mode to USBTMC (not MTP, storage or printer) in its utility menu"
                    )?;
                } else if device.serial.is_none() {
                    writeln!(
                        out,
                        "      the device reports no serial number, which its resource string needs"
                    )?;
                }
            }
        }
    }

    writeln!(out, "Serial ports:")?;
    match &found.serial {
        Err(why) => writeln!(out, "  no serial ports found ({why})")?,
        Ok(list) if list.is_empty() => writeln!(out, "  no serial ports found")?,
        Ok(list) => {
            for port in list {
                let resource = port.resource();
                if port.kind.is_empty() {
                    writeln!(out, "  {resource}")?;
                } else {
                    writeln!(out, "  {resource}  {}", port.kind)?;
                }
                if port.is_tprf_rig() {
                    writeln!(
                        out,
                        "      tprf's own rig firmware: `tprf capture --device {} --dialect tprf-rig --frames N -o DIR`",
                        port.resource()
                    )?;
                } else if let Some(maker) = port.sensor_bridge_maker() {
                    writeln!(
                        out,
                        "      a board by {maker}: if it runs the ams TMF882x driver, `tprf capture --device {} --dialect tmf882x-text --frames N -o DIR`",
                        bridge_resource(&port.port)
                    )?;
                }
            }
        }
    }

    writeln!(
        out,
        "SCPI sockets answering on this machine (loopback, ports {}):",
        ports
            .iter()
            .map(u16::to_string)
            .collect::<Vec<_>>()
            .join(", ")
    )?;
    if local.is_empty() {
        writeln!(out, "  none")?;
    }
    for s in &local {
        writeln!(out, "  {}  {}", s.resource(), s.identity)?;
    }

    if let Some((targets, lan)) = &lan {
        print_lan(&mut out, targets, lan)?;
    }

    writeln!(out, "Simulated instruments:")?;
    for (name, what) in MOCK_DEVICES {
        writeln!(out, "  mock::{name}  {what}")?;
    }
    Ok(())
}

fn print_lan(out: &mut impl Write, targets: &ScanTargets, lan: &lan_scan::LanScan) -> Result<()> {
    writeln!(
        out,
        "LAN instruments (VXI-11 portmapper at {}, DNS-SD at {}, {} s):",
        targets.portmapper,
        targets.mdns,
        targets.wait.as_secs_f64()
    )?;
    for problem in &lan.problems {
        writeln!(out, "  {problem}")?;
    }
    if lan.instruments.is_empty() {
        writeln!(out, "  none answered")?;
    }
    for i in &lan.instruments {
        let resource = i.resource.as_deref().unwrap_or("(no resource)");
        let name = i
            .name
            .as_deref()
            .map(|n| format!(" {n:?}"))
            .unwrap_or_default();
        let identity = match &i.identity {
            Ok(identity) => identity.clone(),
            Err(why) => format!("({why})"),
        };
        writeln!(out, "  {resource}  {identity}")?;
        writeln!(
            out,
            "      found by {}{name} at {}:{}",
            i.found_by, i.address, i.port
        )?;
    }
    Ok(())
}

fn lan_json(lan: &lan_scan::LanScan) -> serde_json::Value {
    serde_json::json!({
        "instruments": lan.instruments.iter().map(|i| serde_json::json!({
            "found_by": i.found_by,
            "name": i.name,
            "address": i.address.to_string(),
            "port": i.port,
            "resource": i.resource,
            "identity": i.identity.as_ref().ok(),
            "why_no_identity": i.identity.as_ref().err(),
        })).collect::<Vec<_>>(),
        "problems": lan.problems,
    })
}

/// The resource that opens a sensor bridge's port at the ams driver's rate.
fn bridge_resource(port: &str) -> String {
    format!(
        "ASRL{port}::{}::INSTR",
        tprf::stream::tmf882x_text::DEFAULT_BAUD
    )
}

fn as_json(found: &discovery::Discovery) -> serde_json::Value {
    let usb = match &found.usb {
        Ok(list) => serde_json::json!(
            list.iter()
                .map(|d| serde_json::json!({
                    "resource": d.resource().map(|r| r.to_string()),
                    "vendor_id": format!("0x{:04X}", d.vendor_id),
                    "product_id": format!("0x{:04X}", d.product_id),
                    "serial": d.serial,
                    "manufacturer": d.manufacturer,
                    "product": d.product,
                    "usbtmc_interfaces": d.usbtmc_interfaces,
                    "accessible": d.access.is_ok(),
                    "advice": d.access.as_ref().err(),
                }))
                .collect::<Vec<_>>()
        ),
        Err(why) => serde_json::json!({ "error": why }),
    };
    let serial = match &found.serial {
        Ok(list) => serde_json::json!(
            list.iter()
                .map(|p| serde_json::json!({
                    "resource": p.resource().to_string(),
                    "kind": p.kind,
                    "tprf_rig": p.is_tprf_rig(),
                    "sensor_bridge": p.sensor_bridge_maker().map(|maker| serde_json::json!({
                        "maker": maker,
                        "tmf882x_text_resource": bridge_resource(&p.port),
                    })),
                }))
                .collect::<Vec<_>>()
        ),
        Err(why) => serde_json::json!({ "error": why }),
    };
    let mocks: Vec<_> = MOCK_DEVICES
        .iter()
        .map(|(name, what)| serde_json::json!({ "resource": format!("mock::{name}"), "description": what }))
        .collect();
    serde_json::json!({ "usb": usb, "serial": serial, "mock": mocks })
}
