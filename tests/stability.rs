//! Stability at the extremes of method §3's ranges (`keelsim::extremes`): at every corner the
//! largest step the critical estimate allows keeps the energy bound and stays finite, a step
//! just above the estimate is refused, and the bound does catch an unstable run.

use keelsim::dynamics::params::ContactRefresh;
use keelsim::extremes::{corners, estimate, run, run_with, scene};
use keelsim::world::SetupError;

#[test]
fn the_largest_step_the_estimate_allows_is_stable_at_every_corner() {
    for c in corners() {
        let est = estimate(&c);
        assert!(est.is_finite() && est > 0.0, "{}: estimate {est}", c.name);
        // Just below the estimate, with the check on: accepted, and stable.
        let dt = 0.999 * est;
        assert!(scene(&c, dt, false).is_ok(), "{}: Δt = {dt:e} refused", c.name);
        let o = run(&c, dt).unwrap();
        assert!(o.stable, "{} at Δt = {dt:e} s: {:?}", c.name, o.failure);
        assert!(
            o.max_kinetic_energy.is_finite() && o.max_kinetic_energy > 0.0,
            "{}: {o:?}",
            c.name
        );
    }
}

/// Held contacts (method §2.8) feed no energy in: at every corner, at the largest step the
/// estimate allows, the run keeps the energy bound with the tolerance at 0.1 mm and at the
/// largest accepted (1 mm).
#[test]
fn held_contacts_keep_the_energy_bound_at_every_corner() {
    for tolerance in [1e-4, keelsim::scenario::MAX_CONTACT_REFRESH_M] {
        let refresh = ContactRefresh {
            tolerance,
            ..ContactRefresh::default()
        };
        for c in corners() {
            let dt = 0.999 * estimate(&c);
            let o = run_with(&c, dt, refresh).unwrap();
            assert!(
                o.stable,
                "{} at Δt = {dt:e} s, tolerance {tolerance:e} m: {:?}",
                c.name, o.failure
            );
        }
    }
}

#[test]
fn a_step_just_above_the_estimate_is_refused_at_every_corner() {
    for c in corners() {
        let est = estimate(&c);
        match scene(&c, 1.01 * est, false) {
            Err(SetupError::TimeStepTooLarge { dt, estimate, .. }) => {
                assert_eq!(dt, 1.01 * est);
                assert!((estimate.dt - est).abs() < 1e-15, "{}", c.name);
            }
            other => panic!("{}: Δt = 1.01 × estimate was not refused: {:?}", c.name, other.err()),
        }
    }
}

/// The energy bound is not vacuous: far above the estimate the reference scene breaks it.
#[test]
fn the_energy_bound_catches_an_unstable_run() {
    let c = &corners()[0];
    let o = run(c, 8.0 * estimate(c)).unwrap();
    assert!(!o.stable, "{o:?}");
}
