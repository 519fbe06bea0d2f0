//! Golden vectors shared with the Python tests (`tests/golden/model.csv`, one model step made
//! by the float64 numpy reference `imuguard._flight`, written independently of this crate).

use svsf_core::{Model, State, VehicleParams};

#[test]
fn model_step_matches_golden_vectors() {
    let mut p = VehicleParams::example_125g();
    p.linear_drag = 0.01;
    let m = Model::new(p, 1e-3).unwrap();
    let text = include_str!("../../../tests/golden/model.csv");
    let mut n = 0;
    for line in text.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|s| s.parse().unwrap()).collect();
        let x = State::from_iterator(v[0..12].iter().map(|a| *a as f32));
        let w = [
            v[12] as f32,
            v[13] as f32,
            v[14] as f32,
            v[15] as f32,
            0.0,
            0.0,
            0.0,
            0.0,
        ];
        let got = m.predict(&x, &w).x;
        for j in 0..12 {
            let want = v[16 + j];
            // f32 state of magnitude up to a few units: a few ulps, plus the f32 rounding of
            // the inputs propagated through one step.
            let tol = 2e-6 * (1.0 + want.abs());
            assert!(
                (got[j] as f64 - want).abs() < tol,
                "row {n} state {j}: {} vs {want}",
                got[j]
            );
        }
        n += 1;
    }
    assert_eq!(n, 200);
}
