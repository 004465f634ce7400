//! Table 1 / Fig. 2 and Fig. 12 of the paper through the real pipeline (rendered planes,
//! the GPU decode): the path per degree of phase at 30 MHz, 120 MHz, 1 GHz and 10 GHz,
//! and the cyclic error of a 2-element cascade below a single MZ's at equal total
//! frequency. GPU tests: they run on lavapipe and fail, never skip, without an adapter.
#![cfg(feature = "figures")]

mod common;

use beatnote_tools::figures::paper::{cyclic_errors, fig12_single_closed_form_m, phase_slopes};
use common::gpu;

#[test]
fn the_path_per_degree_matches_table_1() {
    let slopes = phase_slopes(&gpu()).unwrap();
    assert_eq!(slopes.len(), 4);
    for s in &slopes {
        let closed = s.measured_m_per_degree / s.closed_m_per_degree;
        let paper = s.measured_m_per_degree / s.paper_m_per_degree;
        assert!(
            (closed - 1.0).abs() < 5e-3,
            "{}: {closed} of c/(360 f)",
            s.label
        );
        assert!(
            (paper - 1.0).abs() < 5e-3,
            "{}: {paper} of the paper's",
            s.label
        );
        // One degree a step, ten steps.
        let last = s.points.last().unwrap().1.abs();
        assert!((last - 10.0).abs() < 0.05, "{}: {last}°", s.label);
    }
}

#[test]
fn two_elements_a_side_have_less_cyclic_error_than_one() {
    let e = cyclic_errors(&gpu(), &[1, 3]).unwrap();
    let (h1, h3) = (e[0], e[1]);
    // With the fundamental alone neither has cyclic error (the f32 floor).
    assert!(h1.single_m < 5e-7 && h1.double_m < 5e-7, "{h1:?}");
    // With the 3rd harmonic one MZ shows the closed form; two stay near the floor.
    let closed = fig12_single_closed_form_m();
    assert!(
        (h3.single_m / closed - 1.0).abs() < 0.15,
        "{} vs {closed}",
        h3.single_m
    );
    assert!(h3.double_m < h3.single_m / 10.0, "{h3:?}");
}
