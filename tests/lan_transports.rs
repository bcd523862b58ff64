//! VXI-11 and HiSLIP end to end: tprf's clients against the mock's servers in this process
//! (captures bit-identical to the in-memory link's, the fault catalogue behind each protocol,
//! device clear, locks, abort, hostile clients), `tprf capture` against `tprf mock-scope`
//! through both, and pyvisa-py as a third-party client of both (ignored unless asked for).

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{Ipv4Addr, TcpListener, TcpStream};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};
use tprf::device::scope::{Dialect, Oscilloscope, ScopeSettings, driver_for};
use tprf::device::transport::Transport;
use tprf::device::transport::hislip::HislipTransport;
use tprf::device::transport::hislip::message::{self as hs, MessageType};
use tprf::device::transport::memory::MemoryTransport;
use tprf::device::transport::vxi11::messages::{self as vx, DeviceRead, DeviceReadResponse};
use tprf::device::transport::vxi11::record_io::{RecordReader, write_record};
use tprf::device::transport::vxi11::rpc::{CallHeader, ReplyBody, decode_reply, encode_call};
use tprf::device::transport::vxi11::{CorePort, Vxi11Transport, client::lookup_core_port};
use tprf::mock::hislip_server::serve_hislip;
use tprf::mock::server::{Instrument, InstrumentFactory, ServerLimits};
use tprf::mock::vxi11_server::{Vxi11Ports, serve_vxi11};
use tprf::mock::{MockScope, MockSource};
use tprf::test_support::faults::{Fault, FaultyInstrument};

fn plane_source() -> Arc<MockSource> {
    static SOURCE: OnceLock<Arc<MockSource>> = OnceLock::new();
    SOURCE
        .get_or_init(|| Arc::new(MockSource::from_scene(None, 1).unwrap()))
        .clone()
}

const POINTS: usize = 1_000;
const SHOTS: usize = 2;

fn listener() -> TcpListener {
    TcpListener::bind((Ipv4Addr::LOCALHOST, 0)).unwrap()
}

/// Whether a fault changed what an instrument sent, one flag per instrument made.
type Fired = Arc<Mutex<Vec<Arc<AtomicBool>>>>;

fn scopes(dialect: Dialect, fault: Option<Fault>) -> InstrumentFactory {
    faulty_scopes(dialect, fault, Fired::default())
}

fn faulty_scopes(dialect: Dialect, fault: Option<Fault>, fired: Fired) -> InstrumentFactory {
    Arc::new(move || {
        let scope = MockScope::new(dialect, plane_source(), POINTS);
        match &fault {
            None => Box::new(scope) as Box<dyn Instrument>,
            Some(fault) => {
                let faulty = FaultyInstrument::with_name(scope, "server", [fault.clone()]);
                fired.lock().unwrap().push(faulty.fired());
                Box::new(faulty)
            }
        }
    })
}

/// Servers stop when this is dropped.
struct Stop(Arc<AtomicBool>);
impl Drop for Stop {
    fn drop(&mut self) {
        self.0.store(true, std::sync::atomic::Ordering::Relaxed);
    }
}

fn start_vxi11(make: InstrumentFactory, limits: ServerLimits) -> (Vxi11Ports, Stop) {
    let stop = Arc::new(AtomicBool::new(false));
    let ports = serve_vxi11(
        listener(),
        listener(),
        listener(),
        make,
        limits,
        stop.clone(),
    )
    .unwrap();
    (ports, Stop(stop))
}

fn start_hislip(make: InstrumentFactory, limits: ServerLimits) -> (u16, Stop) {
    let stop = Arc::new(AtomicBool::new(false));
    let l = listener();
    let port = l.local_addr().unwrap().port();
    let s = stop.clone();
    std::thread::spawn(move || serve_hislip(l, make, limits, s));
    (port, Stop(stop))
}

#[derive(Clone, Copy, Debug)]
enum Lan {
    Vxi11,
    Hislip,
}

/// A driver for `dialect` over `lan` to a fresh server whose instruments carry `fault`; the
/// resource name as the transport reports it.
fn lan_driver(
    lan: Lan,
    dialect: Dialect,
    fault: Option<Fault>,
    timeout: Duration,
    fired: Fired,
) -> (Box<dyn Oscilloscope>, String, Stop) {
    let make = faulty_scopes(dialect, fault, fired);
    match lan {
        Lan::Vxi11 => {
            let (ports, stop) = start_vxi11(make, ServerLimits::default());
            let name = format!("TCPIP0::127.0.0.1,{}::inst0::INSTR", ports.core);
            let t = Vxi11Transport::open(
                &name,
                "127.0.0.1",
                CorePort::Direct(ports.core),
                "inst0",
                timeout,
            )
            .unwrap();
            (driver_for(dialect, t), name, stop)
        }
        Lan::Hislip => {
            let (port, stop) = start_hislip(make, ServerLimits::default());
            let name = format!("TCPIP0::127.0.0.1::hislip0,{port}::INSTR");
            let t = HislipTransport::open(&name, "127.0.0.1", port, "hislip0", timeout).unwrap();
            (driver_for(dialect, t), name, stop)
        }
    }
}

/// Identify, configure and take the shots; the raw bytes of each shot taken, and the error
/// that ended the run if one did.
fn run(driver: &mut dyn Oscilloscope) -> (Vec<Vec<u8>>, Option<String>) {
    let mut shots = Vec::new();
    let mut go = || -> Result<(), String> {
        driver.identify().map_err(|e| e.to_string())?;
        driver
            .configure(&ScopeSettings::time_of_flight(1, 2))
            .map_err(|e| e.to_string())?;
        for _ in 0..SHOTS {
            let w = driver
                .acquire(1, Duration::from_millis(300))
                .map_err(|e| e.to_string())?;
            shots.push(w.raw);
        }
        Ok(())
    };
    let error = go().err();
    (shots, error)
}

fn in_memory_reference(dialect: Dialect) -> Vec<Vec<u8>> {
    let scope = MockScope::new(dialect, plane_source(), POINTS);
    let mut driver = driver_for(dialect, MemoryTransport::new(scope, "mock::ref"));
    let (shots, error) = run(driver.as_mut());
    assert_eq!(error, None);
    shots
}

#[test]
fn every_dialect_over_both_protocols_reads_the_in_memory_links_bytes() {
    for dialect in Dialect::ALL {
        let reference = in_memory_reference(dialect);
        for lan in [Lan::Vxi11, Lan::Hislip] {
            let (mut driver, name, _stop) =
                lan_driver(lan, dialect, None, Duration::from_secs(5), Fired::default());
            let (shots, error) = run(driver.as_mut());
            assert_eq!(error, None, "{dialect} over {name}");
            assert_eq!(shots, reference, "{dialect} over {name}");
        }
    }
}

/// The number of commands, counted through a shared counter (the driver owns the link).
fn command_count(dialect: Dialect) -> usize {
    use std::sync::atomic::{AtomicUsize, Ordering};
    struct Counting(MockScope, Arc<AtomicUsize>);
    impl Write for Counting {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            let n = buf.iter().filter(|&&b| b == b'\n').count();
            self.1.fetch_add(n, Ordering::Relaxed);
            self.0.write(buf)
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    impl Read for Counting {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            self.0.read(buf)
        }
    }
    let count = Arc::new(AtomicUsize::new(0));
    let counting = Counting(
        MockScope::new(dialect, plane_source(), POINTS),
        count.clone(),
    );
    let mut driver = driver_for(dialect, MemoryTransport::new(counting, "count"));
    let (_, error) = run(driver.as_mut());
    assert_eq!(error, None);
    count.load(Ordering::Relaxed)
}

/// The fault catalogue behind each protocol: the instrument hangs up (drop), stops answering
/// (stall), garbles a reply (garbage) or sends half of one (cut reply), at the first command,
/// one in the middle and the last (the final data read). Each ends in a clear error naming the
/// resource, within a bounded time, and every shot taken before it is the clean run's.
#[test]
fn the_fault_catalogue_over_vxi11_and_hislip_gives_clear_errors_and_keeps_good_shots() {
    let dialect = Dialect::Rigol;
    let reference = in_memory_reference(dialect);
    let total = command_count(dialect);
    assert!(total > 5, "{total} commands");
    let mut runs = 0;
    let mut absorbed = 0;
    for lan in [Lan::Vxi11, Lan::Hislip] {
        for n in [1, total / 2, total] {
            for fault in [
                Fault::HangUpAtCommand(n),
                Fault::SilentFromCommand(n),
                Fault::GarbledReply(n),
                Fault::HalvedReply(n),
            ] {
                runs += 1;
                let started = Instant::now();
                let fired = Fired::default();
                let (mut driver, name, _stop) = lan_driver(
                    lan,
                    dialect,
                    Some(fault.clone()),
                    Duration::from_millis(400),
                    fired.clone(),
                );
                let (shots, error) = run(driver.as_mut());
                for (i, raw) in shots.iter().enumerate() {
                    assert_eq!(
                        raw,
                        &reference[i],
                        "{lan:?} {fault:?}: shot {} changed",
                        i + 1
                    );
                }
                match error {
                    Some(message) => assert!(
                        message.contains(&name),
                        "{lan:?} {fault:?}: the error does not name the resource: {message}"
                    ),
                    // A reply fault at a command that has no reply changes nothing: then every
                    // shot must have come, unchanged.
                    None => {
                        let changed = fired
                            .lock()
                            .unwrap()
                            .iter()
                            .any(|f| f.load(std::sync::atomic::Ordering::Relaxed));
                        assert!(!changed, "{lan:?} {fault:?} went unnoticed");
                        assert_eq!(shots.len(), SHOTS, "{lan:?} {fault:?}");
                        absorbed += 1;
                    }
                }
                assert!(
                    started.elapsed() < Duration::from_secs(20),
                    "{lan:?} {fault:?} took {:?}",
                    started.elapsed()
                );
            }
        }
    }
    eprintln!("{runs} fault runs over VXI-11 and HiSLIP, {absorbed} changed nothing");
    assert_eq!(runs, 24);
    // The drops and stalls, and every fault at the last command (a data read), must show.
    assert!(absorbed <= 4, "{absorbed} of {runs} runs noticed nothing");
}

#[test]
fn vxi11_is_found_through_the_portmapper_and_its_clear_drops_an_unread_reply() {
    let (ports, _stop) = start_vxi11(scopes(Dialect::Keysight, None), ServerLimits::default());
    let (address, core) = lookup_core_port(
        "test",
        "127.0.0.1",
        ports.portmapper,
        Duration::from_secs(2),
    )
    .unwrap();
    assert_eq!((address.port(), core), (ports.portmapper, ports.core));
    let mut link = Vxi11Transport::open(
        "TCPIP0::127.0.0.1::inst0::INSTR",
        "127.0.0.1",
        CorePort::Portmapper(ports.portmapper),
        "inst0",
        Duration::from_secs(2),
    )
    .unwrap();
    link.write_all(b"*IDN?\n").unwrap();
    link.clear().unwrap();
    link.write_all(b"SYST:ERR?\n").unwrap();
    let mut reply = [0u8; 256];
    let n = link.read(&mut reply).unwrap();
    let text = String::from_utf8_lossy(&reply[..n]);
    assert!(
        text.contains("No error") && link.reply_ended_message(),
        "{text}"
    );
    // A device that is not there is refused with VXI-11's own error.
    let Err(err) = Vxi11Transport::open(
        "x",
        "127.0.0.1",
        CorePort::Direct(ports.core),
        "inst7",
        Duration::from_secs(2),
    ) else {
        panic!("inst7 opened");
    };
    assert!(
        err.to_string().contains("error 3 (device not accessible)"),
        "{err}"
    );
}

/// One raw RPC call on `stream`; the reply's results.
fn raw_call(
    stream: &mut TcpStream,
    xid: u32,
    program: u32,
    procedure: u32,
    args: &[u8],
) -> Vec<u8> {
    let header = CallHeader {
        xid,
        program,
        version: 1,
        procedure,
    };
    write_record(stream, &encode_call(header, args)).unwrap();
    let mut records = RecordReader::new();
    loop {
        if let Some(record) = records.poll(stream, 1 << 21).unwrap() {
            let reply = decode_reply(&record).unwrap();
            assert_eq!(reply.xid, xid);
            let ReplyBody::Success(results) = reply.body else {
                panic!("refused: {:?}", reply.body);
            };
            return results.to_vec();
        }
    }
}

#[test]
fn vxi11_locks_keep_other_links_out_and_abort_ends_a_waiting_read() {
    let (ports, _stop) = start_vxi11(scopes(Dialect::Rigol, None), ServerLimits::default());
    let connect = || {
        let s = TcpStream::connect((Ipv4Addr::LOCALHOST, ports.core)).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        s
    };
    let create = |s: &mut TcpStream, xid| {
        let params = vx::CreateLink {
            client_id: 1,
            lock_device: false,
            lock_timeout_ms: 0,
            device: "inst0".into(),
        };
        vx::CreateLinkResponse::decode(&raw_call(
            s,
            xid,
            vx::DEVICE_CORE_PROGRAM,
            vx::CREATE_LINK,
            &params.encode(),
        ))
        .unwrap()
    };
    let (mut a, mut b) = (connect(), connect());
    let la = create(&mut a, 1);
    let lb = create(&mut b, 1);
    assert_eq!((la.error, lb.error, la.abort_port), (0, 0, ports.abort));
    let lock = vx::Lock {
        link: la.link,
        flags: 0,
        lock_timeout_ms: 0,
    };
    assert_eq!(
        vx::decode_error(&raw_call(
            &mut a,
            2,
            vx::DEVICE_CORE_PROGRAM,
            vx::DEVICE_LOCK,
            &lock.encode()
        )),
        Ok(0)
    );
    let write = |link, data: &'static [u8]| {
        vx::DeviceWrite {
            link,
            io_timeout_ms: 1000,
            lock_timeout_ms: 0,
            flags: vx::FLAG_END,
            data,
        }
        .encode()
    };
    let refused = vx::DeviceWriteResponse::decode(&raw_call(
        &mut b,
        2,
        vx::DEVICE_CORE_PROGRAM,
        vx::DEVICE_WRITE,
        &write(lb.link, b"*IDN?\n"),
    ))
    .unwrap();
    assert_eq!(refused.error, vx::error::DEVICE_LOCKED);
    assert_eq!(
        vx::decode_error(&raw_call(
            &mut a,
            3,
            vx::DEVICE_CORE_PROGRAM,
            vx::DEVICE_UNLOCK,
            &vx::encode_link(la.link)
        )),
        Ok(0)
    );
    let taken = vx::DeviceWriteResponse::decode(&raw_call(
        &mut b,
        3,
        vx::DEVICE_CORE_PROGRAM,
        vx::DEVICE_WRITE,
        &write(lb.link, b"*IDN?\n"),
    ))
    .unwrap();
    assert_eq!((taken.error, taken.size), (0, 6));
    // A read on a link with nothing to say waits (10 s asked); device_abort ends it at once.
    let read = DeviceRead {
        link: la.link,
        request_size: 1000,
        io_timeout_ms: 10_000,
        lock_timeout_ms: 0,
        flags: 0,
        term_char: 0,
    };
    let abort_link = la.link;
    let aborter = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(300));
        let mut s = TcpStream::connect((Ipv4Addr::LOCALHOST, ports.abort)).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        vx::decode_error(&raw_call(
            &mut s,
            9,
            vx::DEVICE_ASYNC_PROGRAM,
            vx::DEVICE_ABORT,
            &vx::encode_link(abort_link),
        ))
    });
    let started = Instant::now();
    let results = raw_call(
        &mut a,
        4,
        vx::DEVICE_CORE_PROGRAM,
        vx::DEVICE_READ,
        &read.encode(),
    );
    let response = DeviceReadResponse::decode(&results, 1000).unwrap();
    assert_eq!(response.error, vx::error::ABORT);
    assert!(
        started.elapsed() < Duration::from_secs(5),
        "{:?}",
        started.elapsed()
    );
    assert_eq!(aborter.join().unwrap(), Ok(0));
    // The answer on the other link ends with END and its newline.
    let read_b = DeviceRead {
        link: lb.link,
        ..read
    };
    let results = raw_call(
        &mut b,
        4,
        vx::DEVICE_CORE_PROGRAM,
        vx::DEVICE_READ,
        &read_b.encode(),
    );
    let response = DeviceReadResponse::decode(&results, 1000).unwrap();
    assert_eq!(response.reason & vx::REASON_END, vx::REASON_END);
    assert!(response.data.starts_with(b"RIGOL TECHNOLOGIES") && response.data.ends_with(b"\n"));
}

#[test]
fn hislip_locks_between_sessions_and_its_device_clear_drops_an_unread_reply() {
    let (port, _stop) = start_hislip(scopes(Dialect::Tektronix, None), ServerLimits::default());
    let open = || {
        HislipTransport::open("h", "127.0.0.1", port, "hislip0", Duration::from_secs(2)).unwrap()
    };
    let (mut a, mut b) = (open(), open());
    assert_ne!(a.session_id(), b.session_id());
    assert_eq!(a.server_version(), hs::PROTOCOL_VERSION_1_0);
    assert!(a.lock(Duration::from_millis(10)).unwrap());
    let started = Instant::now();
    assert!(!b.lock(Duration::from_millis(200)).unwrap());
    assert!(started.elapsed() >= Duration::from_millis(150));
    assert!(b.unlock().is_err(), "b released a lock it did not hold");
    a.unlock().unwrap();
    assert!(b.lock(Duration::from_millis(10)).unwrap());
    b.unlock().unwrap();
    a.write_all(b"*IDN?\n").unwrap();
    // The reply is on its way (or there); the clear drops it.
    std::thread::sleep(Duration::from_millis(50));
    a.clear().unwrap();
    a.write_all(b"*ESR?\n").unwrap();
    let mut reply = [0u8; 256];
    let n = a.read(&mut reply).unwrap();
    assert_eq!(String::from_utf8_lossy(&reply[..n]).trim(), "0");
}

#[test]
fn hislip_shared_locks_are_shared_under_one_string_and_exclude_the_rest() {
    use tprf::device::transport::hislip::{LockInfo, Released};
    let (port, _stop) = start_hislip(scopes(Dialect::Keysight, None), ServerLimits::default());
    let open = || {
        HislipTransport::open("h", "127.0.0.1", port, "hislip0", Duration::from_secs(2)).unwrap()
    };
    let (mut a, mut b, mut c) = (open(), open(), open());
    let quick = Duration::from_millis(10);
    assert!(a.lock_shared("bench 3", quick).unwrap());
    assert!(b.lock_shared("bench 3", quick).unwrap());
    // Another string, and the exclusive lock, wait their timeout and are refused.
    let started = Instant::now();
    assert!(
        !c.lock_shared("bench 4", Duration::from_millis(150))
            .unwrap()
    );
    assert!(started.elapsed() >= Duration::from_millis(100));
    assert!(!c.lock(quick).unwrap());
    assert_eq!(
        c.lock_info().unwrap(),
        LockInfo {
            exclusive_held: false,
            holders: 2
        }
    );
    // Both sharers still talk to the instrument.
    for s in [&mut a, &mut b] {
        s.write_all(b"*IDN?\n").unwrap();
        let mut reply = [0u8; 256];
        let n = s.read(&mut reply).unwrap();
        assert!(String::from_utf8_lossy(&reply[..n]).contains("KEYSIGHT"));
    }
    assert_eq!(a.unlock().unwrap(), Released::Shared);
    assert!(!c.lock(quick).unwrap(), "b still shares");
    // A waiting exclusive request is granted once the last sharer lets go.
    let waiter = std::thread::spawn(move || {
        let granted = c.lock(Duration::from_secs(2)).unwrap();
        (granted, c)
    });
    std::thread::sleep(Duration::from_millis(100));
    assert_eq!(b.unlock().unwrap(), Released::Shared);
    let (granted, mut c) = waiter.join().unwrap();
    assert!(granted);
    assert!(
        !a.lock_shared("bench 3", quick).unwrap(),
        "c holds it exclusively"
    );
    assert!(c.lock_info().unwrap().exclusive_held);
    assert_eq!(c.unlock().unwrap(), Released::Exclusive);
    assert!(c.unlock().is_err(), "c holds nothing now");
    assert!(
        a.lock_shared("", quick).is_err(),
        "an empty string is the exclusive lock's"
    );
}

#[test]
fn a_hislip_session_kept_out_by_a_lock_is_answered_once_the_lock_goes() {
    use tprf::device::transport::Transport;
    let (port, _stop) = start_hislip(scopes(Dialect::Rigol, None), ServerLimits::default());
    let open = || {
        HislipTransport::open("h", "127.0.0.1", port, "hislip0", Duration::from_secs(2)).unwrap()
    };
    let (mut holder, mut other) = (open(), open());
    assert!(holder.lock(Duration::from_millis(10)).unwrap());
    other.set_timeout(Duration::from_millis(300)).unwrap();
    other.write_all(b"*IDN?\n").unwrap();
    let mut reply = [0u8; 256];
    let waited = other.read(&mut reply).unwrap_err();
    assert_eq!(waited.kind(), std::io::ErrorKind::TimedOut, "{waited}");
    // The holder still talks; once it lets go, the waiting query is answered.
    holder.write_all(b"*OPC?\n").unwrap();
    let n = holder.read(&mut reply).unwrap();
    assert_eq!(String::from_utf8_lossy(&reply[..n]).trim(), "1");
    holder.unlock().unwrap();
    other.set_timeout(Duration::from_secs(2)).unwrap();
    let n = other.read(&mut reply).unwrap();
    assert!(String::from_utf8_lossy(&reply[..n]).starts_with("RIGOL TECHNOLOGIES"));
}

/// Read one HiSLIP message from a raw socket.
fn raw_message(s: &mut TcpStream) -> Option<(hs::Header, Vec<u8>)> {
    let mut reader = tprf::device::transport::hislip::message_io::MessageReader::new();
    loop {
        match reader.poll(s, 1 << 20) {
            Ok(Some(m)) => return Some(m),
            Ok(None) => continue,
            Err(_) => return None,
        }
    }
}

#[test]
fn hostile_clients_are_closed_and_never_lock_out_a_good_one() {
    let limits = ServerLimits {
        max_connections: 4,
        line_deadline: Duration::from_millis(500),
        idle_timeout: Duration::from_secs(1),
        evict_stalled_after: Duration::from_millis(300),
        ..ServerLimits::default()
    };
    let (hislip_port, _h) = start_hislip(scopes(Dialect::Siglent, None), limits);
    let (ports, _v) = start_vxi11(scopes(Dialect::Siglent, None), limits);
    // HiSLIP: a bad prologue and an oversized message get a FatalError and the door.
    for bytes in [
        b"XX\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00".to_vec(),
        hs::Header::new(MessageType::Initialize, 0, 0, u64::MAX)
            .encode()
            .to_vec(),
    ] {
        let mut s = TcpStream::connect((Ipv4Addr::LOCALHOST, hislip_port)).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(3))).unwrap();
        s.write_all(&bytes).unwrap();
        let (header, _) = raw_message(&mut s).expect("a FatalError");
        assert_eq!(header.kind, MessageType::FatalError);
        assert!(raw_message(&mut s).is_none(), "the connection stays open");
    }
    // A silent client and one stuck in a partial header / record are closed after the
    // deadline, on both servers.
    let mut idle = Vec::new();
    for port in [hislip_port, hislip_port, ports.core, ports.core] {
        let mut s = TcpStream::connect((Ipv4Addr::LOCALHOST, port)).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(3))).unwrap();
        if idle.len() % 2 == 1 {
            s.write_all(b"HS\x00").unwrap();
        }
        idle.push(s);
    }
    let started = Instant::now();
    for mut s in idle {
        let mut buf = [0u8; 64];
        // Whatever the server says first (a FatalError on HiSLIP), it then closes.
        loop {
            match s.read(&mut buf) {
                Ok(0) => break,
                Ok(_) => continue,
                Err(e) => panic!("still open after {:?}: {e}", started.elapsed()),
            }
        }
    }
    assert!(
        started.elapsed() < Duration::from_secs(3),
        "{:?}",
        started.elapsed()
    );
    // Random bytes on both, then good clients are served.
    let mut noise = 0x1234_5678u32;
    for port in [hislip_port, ports.core, ports.portmapper, ports.abort] {
        let mut s = TcpStream::connect((Ipv4Addr::LOCALHOST, port)).unwrap();
        let bytes: Vec<u8> = (0..4096)
            .map(|_| {
                noise ^= noise << 13;
                noise ^= noise >> 17;
                noise ^= noise << 5;
                noise as u8
            })
            .collect();
        let _ = s.write_all(&bytes);
    }
    let mut h = HislipTransport::open(
        "h",
        "127.0.0.1",
        hislip_port,
        "hislip0",
        Duration::from_secs(3),
    )
    .unwrap();
    let mut v = Vxi11Transport::open(
        "v",
        "127.0.0.1",
        CorePort::Portmapper(ports.portmapper),
        "inst0",
        Duration::from_secs(3),
    )
    .unwrap();
    for link in [&mut h as &mut dyn Transport, &mut v as &mut dyn Transport] {
        link.write_all(b"*IDN?\n").unwrap();
        let mut reply = [0u8; 256];
        let n = link.read(&mut reply).unwrap();
        assert!(reply[..n].starts_with(b"Siglent Technologies"));
    }
}

// -------------------------------------------------------------------------------------------
// Through the binaries.

fn tprf() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tprf"))
}

/// `tprf mock-scope` with its raw socket, VXI-11 and HiSLIP on free loopback ports.
struct LanMock {
    child: Child,
    raw: u16,
    vxi11: Vxi11Ports,
    hislip: u16,
}

impl LanMock {
    fn start(points: u32) -> LanMock {
        let mut child = tprf()
            .args([
                "mock-scope",
                "--listen",
                "127.0.0.1:0",
                "--vxi11-port",
                "0",
                "--hislip-port",
                "0",
            ])
            .args(["--points", &points.to_string()])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
        let mut next = || lines.next().unwrap().unwrap();
        let raw = next().trim().parse().unwrap();
        let vxi: Vec<u16> = next()
            .strip_prefix("vxi11 ")
            .expect("the VXI-11 line")
            .split(' ')
            .map(|p| p.parse().unwrap())
            .collect();
        let hislip = next()
            .strip_prefix("hislip ")
            .expect("the HiSLIP line")
            .trim()
            .parse()
            .unwrap();
        LanMock {
            child,
            raw,
            vxi11: Vxi11Ports {
                portmapper: vxi[0],
                core: vxi[1],
                abort: vxi[2],
            },
            hislip,
        }
    }
}

impl Drop for LanMock {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn capture(device: &str, dir: &Path, env: Option<(&str, String)>) -> Vec<u8> {
    let mut command = tprf();
    command
        .args([
            "capture",
            "--device",
            device,
            "--shots",
            "2",
            "--seconds-per-div",
            "1e-6",
        ])
        .arg("-o")
        .arg(dir);
    if let Some((key, value)) = env {
        command.env(key, value);
    }
    let out = command.output().unwrap();
    assert!(
        out.status.success(),
        "{device}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("capture.json")).unwrap()).unwrap();
    assert_eq!(manifest["resource"].as_str(), Some(device), "{manifest}");
    [1, 2]
        .iter()
        .flat_map(|i| std::fs::read(dir.join(format!("waveform-{i:04}.bin"))).unwrap())
        .collect()
}

#[test]
fn tprf_capture_through_hislip_and_vxi11_records_the_raw_sockets_bytes() {
    let mock = LanMock::start(20_000);
    let dir = tempfile::tempdir().unwrap();
    let raw = capture(
        &format!("TCPIP0::127.0.0.1::{}::SOCKET", mock.raw),
        &dir.path().join("raw"),
        None,
    );
    assert!(raw.len() > 2 * 1000, "{} bytes", raw.len());
    let hislip = capture(
        &format!("TCPIP0::127.0.0.1::hislip0,{}::INSTR", mock.hislip),
        &dir.path().join("hislip"),
        None,
    );
    assert_eq!(hislip, raw);
    let direct = capture(
        &format!("TCPIP0::127.0.0.1,{}::inst0::INSTR", mock.vxi11.core),
        &dir.path().join("vxi11-direct"),
        None,
    );
    assert_eq!(direct, raw);
    let mapped = capture(
        "TCPIP0::127.0.0.1::inst0::INSTR",
        &dir.path().join("vxi11-portmapper"),
        Some((
            "TPRF_VXI11_PORTMAPPER_PORT",
            mock.vxi11.portmapper.to_string(),
        )),
    );
    assert_eq!(mapped, raw);
    // The default portmapper port (111) has nothing there: a clear error naming the fix.
    let out = tprf()
        .args([
            "capture",
            "--device",
            "TCPIP0::127.0.0.1::INSTR",
            "--shots",
            "1",
        ])
        .arg("-o")
        .arg(dir.path().join("none"))
        .env("TPRF_VXI11_PORTMAPPER_PORT", mock.raw.to_string())
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("portmapper"), "{stderr}");
}

/// pyvisa-py (a third-party VISA) through both protocols: `.ci/run` installs it and runs this
/// with `--ignored`; without it the test fails, saying so. pyvisa-py cannot ask a portmapper
/// on a port other than 111, so it is given the core channel's port (`HOST,PORT`, its own
/// syntax, which bypasses the portmapper).
#[test]
#[ignore = "needs python3 with pyvisa and pyvisa-py (pip install pyvisa pyvisa-py); run with --ignored"]
fn pyvisa_reads_the_same_waveform_over_vxi11_and_hislip_as_over_the_raw_socket() {
    let mock = LanMock::start(300_000);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/pyvisa_client.py");
    let read = |target: String| -> serde_json::Value {
        let out = Command::new("python3")
            .arg(&script)
            .arg(&target)
            .output()
            .unwrap_or_else(|e| {
                panic!("cannot run python3 ({e}): this test needs python3 with pyvisa")
            });
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert_ne!(
            out.status.code(),
            Some(77),
            "pyvisa is missing: {}",
            stdout.trim()
        );
        assert!(
            out.status.success(),
            "{target}: {stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_str(stdout.trim()).unwrap()
    };
    let raw = read(mock.raw.to_string());
    assert_eq!(raw["received"], 300_000);
    for target in [
        format!("TCPIP0::127.0.0.1,{}::inst0::INSTR", mock.vxi11.core),
        format!("TCPIP0::127.0.0.1::hislip0,{}::INSTR", mock.hislip),
    ] {
        let report = read(target.clone());
        assert!(
            report["identity"]
                .as_str()
                .unwrap()
                .starts_with("RIGOL TECHNOLOGIES,DS1054Z")
        );
        assert_eq!(report["received"], 300_000, "{target}");
        assert_eq!(report["sha256"], raw["sha256"], "{target}");
    }
}
