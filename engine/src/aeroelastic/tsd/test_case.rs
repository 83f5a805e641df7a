//! The test wing of the coupled-run tests.

use flutter_proto::Case;

/// A Goland-like beam wing (AR 2 x 2) on the coarse mesh, at `alpha_deg`.
pub(super) fn case(alpha_deg: f64) -> Case {
    let text = format!(
        r#"
name = "tsd-coupling-test"
[planform]
root_chord_m = 1.8288
tip_chord_m = 1.8288
semispan_m = 3.6576
leading_edge_sweep_deg = 0.0
[section]
kind = "parabolic-arc"
thickness_ratio = 0.04
[structure]
kind = "beam"
elastic_axis_chord_fraction = 0.33
center_of_gravity_chord_fraction = 0.43
mass_per_length_kg_m = 35.71
inertia_about_elastic_axis_kg_m = 8.64
bending_stiffness_n_m2 = 9.77e6
torsion_stiffness_n_m2 = 0.987e6
elements = 8
modes = 2
structural_damping_g = 0.0
[flow]
gamma = 1.4
alpha_deg = {alpha_deg}
speed_of_sound_m_s = 340.29
[sweep]
machs = [0.5]
q_min_pa = 100.0
q_max_pa = 40000.0
[run]
initial_q = [0.0254]
cycles = 1.0
[tsd]
grid = "coarse"
cross_terms = false
time_step = 0.2
steady_max_steps = 600
steady_tolerance = 1e-3
"#
    );
    Case::from_toml_str(&text, "test.toml", std::path::Path::new(".")).expect("test case")
}
