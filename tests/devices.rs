//! Drivers against the mock scopes, end to end without hardware: every dialect over the in-memory
//! transport, checked against the physics of the built-in plane scene.

use std::sync::{Arc, OnceLock};
use std::time::Duration;
use tprf::device::mock::signal::SignalModel;
use tprf::device::mock::{MockScope, MockSource};
use tprf::device::scope::{Dialect, Oscilloscope, ScopeSettings, driver_for};
use tprf::device::transport::memory::MemoryTransport;

fn plane_source() -> Arc<MockSource> {
    static SOURCE: OnceLock<Arc<MockSource>> = OnceLock::new();
    SOURCE
        .get_or_init(|| Arc::new(MockSource::from_scene(None, SignalModel::default()).unwrap()))
        .clone()
}

fn mock_driver(dialect: Dialect, points: usize) -> Box<dyn Oscilloscope> {
    let scope = MockScope::new(dialect, plane_source(), points);
    driver_for(
        dialect,
        MemoryTransport::new(scope, format!("mock::{dialect}")),
    )
}

#[test]
fn every_dialect_reads_a_pulse_whose_area_matches_the_closed_form() {
    // REFERENCE.md 1: flat detector 1 m over the plane, 60 degree cone, albedo 0.5, 1 J:
    // (64/5) rho I h^3 ((2h)^-5 - (4h)^-5) J m^-2 per joule emitted.
    let intensity = 1.0 / (4.0 * std::f64::consts::PI);
    let exposure = 64.0 / 5.0 * 0.5 * intensity * (2f64.powi(-5) - 4f64.powi(-5));
    let m = SignalModel::default();
    let area_v_s = exposure
        * m.pulse_energy_j
        * m.detector_area_m2
        * m.responsivity_a_per_w
        * m.transimpedance_ohm;
    for dialect in Dialect::ALL {
        let mut scope = mock_driver(dialect, 20_000);
        let id = scope.identify().unwrap();
        assert_eq!(Dialect::from_identity(&id), Some(dialect), "{id}");
        let settings = ScopeSettings::time_of_flight(1, 64);
        scope.configure(&settings).unwrap();
        let w = scope.acquire(1, Duration::from_secs(1)).unwrap();
        assert_eq!(w.len(), 20_000, "{dialect}");
        assert_eq!(w.raw.len(), 20_000);
        let area: f64 = w.volts.iter().map(|&v| f64::from(v)).sum::<f64>() * w.dt_s;
        assert!(
            (area / area_v_s - 1.0).abs() < 0.03,
            "{dialect}: pulse area {area:e} V s, closed form {area_v_s:e}"
        );
        // The light arrives after 2 m of travel (6.67 ns), spread by the pulse and the filter.
        let peak = (0..w.len())
            .max_by(|&a, &b| w.volts[a].total_cmp(&w.volts[b]))
            .unwrap();
        let peak_s = w.time_s(peak);
        assert!(
            (6.5e-9..9e-9).contains(&peak_s),
            "{dialect}: peak at {peak_s:e} s"
        );
        // Codes decode with the vendor's formula: the raw bytes and the volts agree.
        for (code, &v) in w.codes().zip(&w.volts).step_by(997) {
            assert_eq!(w.formula.volts(f64::from(code)) as f32, v);
        }
    }
}

#[test]
fn long_records_are_read_in_the_vendors_chunks() {
    // 600 000 points: Rigol needs three :WAV:DATA? reads of at most 250 000.
    let mut scope = mock_driver(Dialect::Rigol, 600_000);
    scope
        .configure(&ScopeSettings::time_of_flight(1, 1))
        .unwrap();
    let w = scope.acquire(1, Duration::from_secs(1)).unwrap();
    assert_eq!(w.len(), 600_000);
    // Each chunk continues the last: noise only far from the pulse, and no repeated block.
    assert_ne!(w.raw[..250_000], w.raw[250_000..500_000]);
}
