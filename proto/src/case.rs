//! Case files: one wing, its structure, its flow and its sweep, in SI units.
//!
//! Parsing goes in two stages. The TOML is first read into `Raw*` mirrors in which
//! every field is optional and unknown fields are refused (`[structure]` as an enum
//! tagged by its `kind`); [`Case::from_toml_str`] then builds the [`Case`] (required
//! fields, defaults, the files it names) and runs [`Case::check`], the one check of a
//! case's values, which the bus codec also runs on a decoded case. Every error names
//! the file, the dotted field path and the offending value ([`CaseError`]).
//!
//! Files a case refers to (a tabulated section, a mode table) are resolved relative to
//! the case file's directory and read at load time, so that a [`Case`] is plain,
//! self-contained data.

use crate::check::{bad, count, finite, positive, range, text, VResult, ValidationError};
use crate::limits;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

/// A free-stream Mach number. The range this build flies is stated once, here:
/// [`Mach::MIN`] to [`Mach::MAX`] (= [`limits::MAX_MACH`]), checked by [`Mach::new`]
/// and [`Mach::check`]; the case ([`Case::check`]), the bus messages and the command
/// line all check with it. Serialized as the bare number (serde transparent): case
/// files and bus bytes are those of an `f64`.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Mach(f64);

impl Mach {
    /// Lowest Mach number (M = 0 is incompressible flow).
    pub const MIN: f64 = 0.0;
    /// Highest Mach number.
    pub const MAX: f64 = limits::MAX_MACH;

    /// A Mach number within [`Mach::MIN`, `Mach::MAX`]; the error names `mach`.
    pub fn new(m: f64) -> Result<Mach, ValidationError> {
        Mach::check("mach", m)?;
        Ok(Mach(m))
    }
    /// Checks that `m` is a Mach number within the range, naming `field`.
    pub fn check(field: &str, m: f64) -> Result<(), ValidationError> {
        range(
            field,
            m,
            Mach::MIN,
            Mach::MAX,
            "free-stream Mach number (at most the TSD solver's 1.2; strip theory and the doublet lattice are subsonic)",
        )
    }
    /// The value as read, checked later by [`Case::check`].
    fn unchecked(m: f64) -> Mach {
        Mach(m)
    }
    /// The number.
    pub fn get(self) -> f64 {
        self.0
    }
}

impl From<Mach> for f64 {
    fn from(m: Mach) -> f64 {
        m.0
    }
}

impl fmt::Display for Mach {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(&self.0, f)
    }
}

/// The mesh recipes of the transonic small-disturbance solver (`tsd.grid`). Serialized
/// by name ("paper", "coarse", "fine") in case files and on the bus alike.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(into = "String", try_from = "String")]
pub enum TsdGrid {
    /// The seed paper's 60 x 20 x 40 mesh.
    Paper,
    /// A coarse mesh for tests and quick looks.
    Coarse,
    /// A finer mesh than the paper's.
    Fine,
}

impl TsdGrid {
    /// Every recipe, in the order of its name list.
    pub const ALL: [TsdGrid; 3] = [TsdGrid::Paper, TsdGrid::Coarse, TsdGrid::Fine];
    /// The recipe's name.
    pub fn name(self) -> &'static str {
        match self {
            TsdGrid::Paper => "paper",
            TsdGrid::Coarse => "coarse",
            TsdGrid::Fine => "fine",
        }
    }
}

impl fmt::Display for TsdGrid {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for TsdGrid {
    type Err = String;
    fn from_str(s: &str) -> Result<TsdGrid, String> {
        TsdGrid::ALL
            .into_iter()
            .find(|g| g.name() == s)
            .ok_or_else(|| "must be \"paper\", \"coarse\" or \"fine\"".to_string())
    }
}

/// Compares by name (`case.tsd.grid == "coarse"`).
impl PartialEq<&str> for TsdGrid {
    fn eq(&self, other: &&str) -> bool {
        self.name() == *other
    }
}

impl From<TsdGrid> for String {
    fn from(g: TsdGrid) -> String {
        g.name().to_string()
    }
}

impl TryFrom<String> for TsdGrid {
    type Error = String;
    fn try_from(s: String) -> Result<TsdGrid, String> {
        s.parse()
    }
}

/// A validated case. Every length is in metres, every angle in degrees where the
/// field name says so, every pressure in pascals.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Case {
    /// Short name of the case, used in output file names.
    pub name: String,
    pub planform: Planform,
    pub section: Section,
    pub structure: Structure,
    pub flow: Flow,
    pub sweep: SweepPlan,
    pub run: RunPlan,
    pub tsd: TsdPlan,
    /// How results are quoted in flight terms (`[envelope]`, `[speed_index]`).
    pub flight: FlightPlan,
}

/// A straight-tapered wing half: leading edge a straight line from the root leading
/// edge (x = 0, y = 0) to the tip leading edge. x is streamwise aft, y spanwise outboard.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Planform {
    /// Root chord, m.
    pub root_chord_m: f64,
    /// Tip chord, m.
    pub tip_chord_m: f64,
    /// Semispan (root to tip), m.
    pub semispan_m: f64,
    /// Leading-edge sweep angle, degrees (positive swept back).
    pub leading_edge_sweep_deg: f64,
}

impl Planform {
    /// Local chord at span station `y_m` (m), m.
    pub fn chord_m(&self, y_m: f64) -> f64 {
        let eta = (y_m / self.semispan_m).clamp(0.0, 1.0);
        self.root_chord_m + (self.tip_chord_m - self.root_chord_m) * eta
    }
    /// Streamwise position of the leading edge at span station `y_m`, m.
    pub fn leading_edge_x_m(&self, y_m: f64) -> f64 {
        y_m * self.leading_edge_sweep_deg.to_radians().tan()
    }
    /// Planform area of the half wing, m^2.
    pub fn area_m2(&self) -> f64 {
        0.5 * (self.root_chord_m + self.tip_chord_m) * self.semispan_m
    }
}

/// Wing section (the same at every span station), symmetric or cambered thin section
/// given by its upper and lower ordinates as fractions of the local chord.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Section {
    /// Symmetric parabolic arc (biconvex): z/c = +-2 tau x/c (1 - x/c).
    ParabolicArc {
        /// Maximum thickness over chord.
        thickness_ratio: f64,
    },
    /// NACA four-digit section.
    Naca4 {
        /// The four digits, e.g. "0012".
        code: String,
        /// Maximum camber, fraction of chord.
        max_camber: f64,
        /// Chordwise position of maximum camber, fraction of chord.
        camber_position: f64,
        /// Maximum thickness over chord.
        thickness_ratio: f64,
    },
    /// Tabulated symmetric half-thickness z/c against x/c, x/c rising from 0 to 1.
    Table {
        /// The file it was read from, for the record.
        file: String,
        /// Points (x/c, z/c), x/c strictly increasing from 0 to 1.
        half_thickness: Vec<(f64, f64)>,
    },
}

/// Structural model of the wing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Structure {
    Beam(BeamStructure),
    Modes(ModeTable),
}

impl Structure {
    /// Number of modes kept.
    pub fn mode_count(&self) -> usize {
        match self {
            Structure::Beam(b) => b.modes,
            Structure::Modes(m) => m.frequencies_hz.len(),
        }
    }
    /// Structural damping coefficient g (Eq. 27), the same for every mode.
    pub fn structural_damping_g(&self) -> f64 {
        match self {
            Structure::Beam(b) => b.structural_damping_g,
            Structure::Modes(m) => m.structural_damping_g,
        }
    }
}

/// A uniform cantilever beam along the elastic axis, clamped at the root, with bending
/// and torsion coupled through the offset of the centre of gravity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BeamStructure {
    /// Elastic axis position, fraction of local chord aft of the leading edge.
    pub elastic_axis_chord_fraction: f64,
    /// Centre of gravity position, fraction of local chord aft of the leading edge.
    pub center_of_gravity_chord_fraction: f64,
    /// Mass per unit span, kg/m.
    pub mass_per_length_kg_m: f64,
    /// Mass moment of inertia per unit span about the elastic axis, kg m^2/m = kg m.
    pub inertia_about_elastic_axis_kg_m: f64,
    /// Bending stiffness EI, N m^2.
    pub bending_stiffness_n_m2: f64,
    /// Torsional stiffness GJ, N m^2.
    pub torsion_stiffness_n_m2: f64,
    /// Number of beam finite elements.
    pub elements: usize,
    /// Number of modes kept.
    pub modes: usize,
    /// Structural damping coefficient g for every mode (Eq. 27), dimensionless.
    pub structural_damping_g: f64,
}

/// Tabulated natural modes: frequencies, generalised masses and normal deflections at
/// points of the planform, converted to SI at load time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModeTable {
    /// The file the deflections were read from, for the record.
    pub file: String,
    /// Natural frequency of each kept mode, Hz.
    pub frequencies_hz: Vec<f64>,
    /// Generalised mass of each kept mode, kg m^2 (integral of m phi^2 with phi in m
    /// per unit generalised coordinate).
    pub generalized_masses_kg_m2: Vec<f64>,
    /// Planform points (x, y), m: x streamwise from the root leading edge, y spanwise.
    pub points_m: Vec<(f64, f64)>,
    /// deflections_m[mode][point]: normal deflection, m per unit generalised coordinate.
    pub deflections_m: Vec<Vec<f64>>,
    /// Structural damping coefficient g for every mode (Eq. 27), dimensionless.
    pub structural_damping_g: f64,
}

/// How the free-stream velocity is set at each Mach number.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum VelocityRule {
    /// The same velocity at every Mach number, m/s (the seed paper's practice).
    Fixed { velocity_m_s: f64 },
    /// V = M a with the given speed of sound, m/s.
    FromMach { speed_of_sound_m_s: f64 },
    /// Matched point in the International Standard Atmosphere (ISO 2533): each run at
    /// (M, Q) flies at the altitude where Q = gamma p(h) M^2 / 2, with V = M a(h) and
    /// rho = rho(h) (`flutter_engine::atmosphere`).
    StandardAtmosphere,
}

/// Free-stream conditions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Flow {
    /// Ratio of specific heats.
    pub gamma: f64,
    /// Geometric angle of attack of the wing root, degrees.
    pub alpha_deg: f64,
    pub velocity: VelocityRule,
}

impl Flow {
    /// Free-stream velocity at Mach number `mach`, m/s; `None` for the standard
    /// atmosphere, where it depends on Q too (`flutter_engine::plan::flight_condition`).
    pub fn velocity_m_s(&self, mach: f64) -> Option<f64> {
        match self.velocity {
            VelocityRule::Fixed { velocity_m_s } => Some(velocity_m_s),
            VelocityRule::FromMach { speed_of_sound_m_s } => Some(mach * speed_of_sound_m_s),
            VelocityRule::StandardAtmosphere => None,
        }
    }
}

/// How results are quoted in flight terms.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct FlightPlan {
    /// The flight envelope the flutter margin is stated against (`[envelope]`).
    pub envelope: Option<Envelope>,
    /// Reference of the flutter speed index (`[speed_index]`).
    pub speed_index: Option<SpeedIndexReference>,
}

/// What an envelope table limits at each Mach number.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum EnvelopeLimit {
    /// The highest dynamic pressure flown, Pa.
    DynamicPressurePa,
    /// The lowest altitude flown (geometric, standard atmosphere), m.
    AltitudeM,
}

/// The flight envelope: a limit against Mach number, linear between the points.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Envelope {
    /// Mach numbers, strictly increasing.
    pub machs: Vec<Mach>,
    pub limit: EnvelopeLimit,
    /// The limit at each Mach number (Pa or m, as `limit` says).
    pub values: Vec<f64>,
}

impl Envelope {
    /// The limit at `mach`, linear between the table's points; `None` outside them.
    pub fn value_at(&self, mach: f64) -> Option<f64> {
        let m: Vec<f64> = self.machs.iter().map(|m| m.get()).collect();
        let v = &self.values;
        if !(mach >= m[0] && mach <= m[m.len() - 1]) {
            return None;
        }
        let i = m.windows(2).position(|w| mach <= w[1]).unwrap_or(0);
        if m.len() == 1 {
            return Some(v[0]);
        }
        let t = (mach - m[i]) / (m[i + 1] - m[i]);
        Some(v[i] + t * (v[i + 1] - v[i]))
    }
}

/// The reference of the flutter speed index `V / (b_s omega_alpha sqrt(mu))`,
/// `mu = m / (rho v)` (the AGARD 445.6 convention: b_s the root semichord, omega_alpha
/// the first torsion mode's natural frequency, v the reference volume, for a wing the
/// conical frustum on its root and tip chords).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpeedIndexReference {
    /// The reference torsion mode, 0-based (the case file counts from 1).
    pub torsion_mode: usize,
    /// Reference volume, m^3.
    pub volume_m3: f64,
    /// Mass of the wing panel, kg (for the mass ratio mu).
    pub mass_kg: f64,
    /// Reference semichord b_s, m (default: the root semichord).
    pub semichord_m: f64,
}

/// The flutter sweep: Mach numbers and the range of dynamic pressure searched.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepPlan {
    /// Free-stream Mach numbers of the boundary.
    pub machs: Vec<Mach>,
    /// Lowest dynamic pressure searched, Pa.
    pub q_min_pa: f64,
    /// Highest dynamic pressure searched, Pa.
    pub q_max_pa: f64,
    /// Convergence of the search: stop when the flutter Q's predicted error is below a
    /// quarter of this (relative), or the bracket |dQ|/Q is below this.
    pub q_rel_tolerance: f64,
    /// Most flutter-point runs per Mach number.
    pub max_runs_per_mach: usize,
}

impl SweepPlan {
    /// The Mach numbers as plain numbers.
    pub fn mach_numbers(&self) -> Vec<f64> {
        self.machs.iter().map(|m| m.get()).collect()
    }
}

/// One coupled time integration: initial condition, length and output rate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunPlan {
    /// Initial generalised displacement of each mode (missing modes are zero), in the
    /// mode's normalisation (m of deflection at the normalisation point for beam modes).
    pub initial_q: Vec<f64>,
    /// Initial generalised velocity of each mode, units of q per second.
    pub initial_qdot: Vec<f64>,
    /// Length of the record in cycles of the lowest natural frequency (used when
    /// `steps` is not given).
    pub cycles: f64,
    /// Time steps per period of the highest kept natural frequency (used when
    /// `time_step_s` is not given).
    pub steps_per_period: usize,
    /// Fixed number of steps, overriding `cycles`.
    pub steps: Option<usize>,
    /// Fixed time step, s, overriding `steps_per_period`.
    pub time_step_s: Option<f64>,
    /// One sample of q(t) is kept every this many steps.
    pub sample_stride: usize,
}

/// Options of the transonic small-disturbance solver.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TsdPlan {
    /// Mesh recipe.
    pub grid: TsdGrid,
    /// Keep the G and H cross terms of the modified TSD equation.
    pub cross_terms: bool,
    /// Nondimensional time step (time scaled by c_r / U).
    pub time_step: f64,
    /// Most steps of a steady solution.
    pub steady_max_steps: usize,
    /// Relative residual at which a steady solution has converged.
    pub steady_tolerance: f64,
}

/// A case-file error: which file, which field, which value, and what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CaseError {
    #[error("{file}: cannot read: {reason}")]
    Io { file: String, reason: String },
    #[error("{file}: not valid TOML for a case: {reason}")]
    Syntax { file: String, reason: String },
    #[error("{file}: field `{field}` = {value}: {reason}")]
    Field {
        file: String,
        field: String,
        value: String,
        reason: String,
    },
    #[error("{file}: field `{field}` is missing: {reason}")]
    Missing {
        file: String,
        field: String,
        reason: String,
    },
}

impl CaseError {
    /// The dotted field path the error is about, if any.
    pub fn field(&self) -> Option<&str> {
        match self {
            CaseError::Field { field, .. } | CaseError::Missing { field, .. } => Some(field),
            _ => None,
        }
    }
}

// ---------------------------------------------------------------------------------
// Raw TOML mirror: the case file's shape, every field optional, unknown fields refused.

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCase {
    name: Option<String>,
    planform: Option<RawPlanform>,
    section: Option<RawSection>,
    /// Read as a table first, so that a missing or unknown `kind` is named as a field;
    /// then as the tagged [`RawStructure`].
    structure: Option<toml::Table>,
    flow: Option<RawFlow>,
    sweep: Option<RawSweep>,
    run: Option<RawRun>,
    tsd: Option<RawTsd>,
    envelope: Option<RawEnvelope>,
    speed_index: Option<RawSpeedIndex>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEnvelope {
    mach: Option<Vec<f64>>,
    q_pa: Option<Vec<f64>>,
    altitude_m: Option<Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpeedIndex {
    torsion_mode: Option<i64>,
    reference_volume_m3: Option<f64>,
    mass_kg: Option<f64>,
    semichord_m: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlanform {
    root_chord_m: Option<f64>,
    tip_chord_m: Option<f64>,
    semispan_m: Option<f64>,
    leading_edge_sweep_deg: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSection {
    kind: Option<String>,
    thickness_ratio: Option<f64>,
    code: Option<String>,
    file: Option<String>,
}

/// The `[structure]` table, by its `kind`: each kind takes only its own fields.
#[derive(Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
enum RawStructure {
    Beam(RawBeam),
    Modes(RawModes),
}

impl RawStructure {
    const KINDS: [&'static str; 2] = ["beam", "modes"];
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBeam {
    elastic_axis_chord_fraction: Option<f64>,
    center_of_gravity_chord_fraction: Option<f64>,
    mass_per_length_kg_m: Option<f64>,
    inertia_about_elastic_axis_kg_m: Option<f64>,
    bending_stiffness_n_m2: Option<f64>,
    torsion_stiffness_n_m2: Option<f64>,
    elements: Option<i64>,
    modes: Option<i64>,
    structural_damping_g: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawModes {
    file: Option<String>,
    length_unit: Option<String>,
    frequencies_hz: Option<Vec<f64>>,
    generalized_masses_kg_m2: Option<Vec<f64>>,
    modes: Option<i64>,
    structural_damping_g: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFlow {
    gamma: Option<f64>,
    alpha_deg: Option<f64>,
    velocity_m_s: Option<f64>,
    speed_of_sound_m_s: Option<f64>,
    atmosphere: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSweep {
    machs: Option<Vec<f64>>,
    q_min_pa: Option<f64>,
    q_max_pa: Option<f64>,
    q_rel_tolerance: Option<f64>,
    max_runs_per_mach: Option<i64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRun {
    initial_q: Option<Vec<f64>>,
    initial_qdot: Option<Vec<f64>>,
    cycles: Option<f64>,
    steps_per_period: Option<i64>,
    steps: Option<i64>,
    time_step_s: Option<f64>,
    sample_stride: Option<i64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTsd {
    grid: Option<String>,
    cross_terms: Option<bool>,
    time_step: Option<f64>,
    steady_max_steps: Option<i64>,
    steady_tolerance: Option<f64>,
}

/// Parse-time context: carries the file name for error messages and the directory the
/// files a case names are read from.
struct Ctx<'a> {
    file: &'a str,
    dir: PathBuf,
}

impl Ctx<'_> {
    fn bad(&self, field: &str, value: impl fmt::Display, reason: impl Into<String>) -> CaseError {
        CaseError::Field {
            file: self.file.to_string(),
            field: field.to_string(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }
    fn missing(&self, field: &str, reason: impl Into<String>) -> CaseError {
        CaseError::Missing {
            file: self.file.to_string(),
            field: field.to_string(),
            reason: reason.into(),
        }
    }
    fn req<T>(&self, v: Option<T>, field: &str, what: &str) -> Result<T, CaseError> {
        v.ok_or_else(|| self.missing(field, what))
    }
    /// A whole number of the file as a count (the range is [`Case::check`]'s).
    fn whole(&self, v: i64, field: &str) -> Result<usize, CaseError> {
        usize::try_from(v).map_err(|_| self.bad(field, v, "must be a whole number, not negative"))
    }
    fn opt_whole(&self, v: Option<i64>, field: &str) -> Result<Option<usize>, CaseError> {
        v.map(|v| self.whole(v, field)).transpose()
    }
    /// A value refused by [`Case::check`], as an error of this file.
    fn refused(&self, e: ValidationError) -> CaseError {
        CaseError::Field {
            file: self.file.to_string(),
            field: e.field,
            value: e.value,
            reason: e.reason,
        }
    }
    fn read(&self, rel: &str, field: &str) -> Result<(String, String), CaseError> {
        let path = self.dir.join(rel);
        let shown = path.display().to_string();
        std::fs::read_to_string(&path)
            .map(|s| (shown.clone(), s))
            .map_err(|e| {
                self.bad(
                    field,
                    format!("{rel:?}"),
                    format!("cannot read {shown}: {e}"),
                )
            })
    }
}

impl Case {
    /// Reads and validates a case file. Files it names are resolved relative to it.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Case, CaseError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| CaseError::Io {
            file: file.clone(),
            reason: e.to_string(),
        })?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::from_toml_str(&text, &file, &dir)
    }

    /// Parses and validates case text; `file` names it in errors and `dir` resolves the
    /// files it refers to. Parsing builds the case (required fields, kinds, defaults,
    /// the files it names); [`Case::check`] then checks every value.
    pub fn from_toml_str(text: &str, file: &str, dir: &Path) -> Result<Case, CaseError> {
        let raw: RawCase = toml::from_str(text).map_err(|e| CaseError::Syntax {
            file: file.to_string(),
            reason: e.to_string().trim().to_string(),
        })?;
        let cx = Ctx {
            file,
            dir: dir.to_path_buf(),
        };
        let name = cx.req(raw.name, "name", "the case needs a name")?;
        let planform = parse_planform(
            &cx,
            cx.req(raw.planform, "planform", "a [planform] table is required")?,
        )?;
        let section = parse_section(
            &cx,
            cx.req(raw.section, "section", "a [section] table is required")?,
        )?;
        let structure = parse_structure(
            &cx,
            cx.req(
                raw.structure,
                "structure",
                "a [structure] table is required",
            )?,
        )?;
        let flow = parse_flow(&cx, cx.req(raw.flow, "flow", "a [flow] table is required")?)?;
        let sweep = parse_sweep(
            &cx,
            cx.req(raw.sweep, "sweep", "a [sweep] table is required")?,
        )?;
        let run = parse_run(&cx, raw.run.unwrap_or_default())?;
        let tsd = parse_tsd(&cx, raw.tsd.unwrap_or_default())?;
        let flight = FlightPlan {
            envelope: raw.envelope.map(|e| parse_envelope(&cx, e)).transpose()?,
            speed_index: raw
                .speed_index
                .map(|r| parse_speed_index(&cx, r, &planform))
                .transpose()?,
        };
        let case = Case {
            name,
            planform,
            section,
            structure,
            flow,
            sweep,
            run,
            tsd,
            flight,
        };
        case.check().map_err(|e| cx.refused(e))?;
        Ok(case)
    }
}

fn parse_envelope(cx: &Ctx, r: RawEnvelope) -> Result<Envelope, CaseError> {
    let machs = cx.req(r.mach, "envelope.mach", "Mach numbers of the envelope")?;
    let (limit, values) = match (r.q_pa, r.altitude_m) {
        (Some(q), None) => (EnvelopeLimit::DynamicPressurePa, q),
        (None, Some(h)) => (EnvelopeLimit::AltitudeM, h),
        (Some(_), Some(_)) => {
            return Err(cx.bad(
                "envelope.altitude_m",
                "(set together with q_pa)",
                "give the limit either as q_pa or as altitude_m, not both",
            ))
        }
        (None, None) => {
            return Err(cx.missing(
                "envelope.q_pa",
                "give the highest dynamic pressure q_pa (Pa) or the lowest altitude_m (m) at each Mach number",
            ))
        }
    };
    Ok(Envelope {
        machs: machs.into_iter().map(Mach::unchecked).collect(),
        limit,
        values,
    })
}

fn parse_speed_index(
    cx: &Ctx,
    r: RawSpeedIndex,
    planform: &Planform,
) -> Result<SpeedIndexReference, CaseError> {
    let mode = cx.req(
        r.torsion_mode,
        "speed_index.torsion_mode",
        "the reference torsion mode, counted from 1",
    )?;
    if mode < 1 {
        return Err(cx.bad("speed_index.torsion_mode", mode, "modes are counted from 1"));
    }
    Ok(SpeedIndexReference {
        torsion_mode: mode as usize - 1,
        volume_m3: cx.req(
            r.reference_volume_m3,
            "speed_index.reference_volume_m3",
            "reference volume of the mass ratio, m^3",
        )?,
        mass_kg: cx.req(
            r.mass_kg,
            "speed_index.mass_kg",
            "mass of the wing panel, kg",
        )?,
        semichord_m: r.semichord_m.unwrap_or(0.5 * planform.root_chord_m),
    })
}

fn parse_planform(cx: &Ctx, r: RawPlanform) -> Result<Planform, CaseError> {
    Ok(Planform {
        root_chord_m: cx.req(r.root_chord_m, "planform.root_chord_m", "root chord in m")?,
        tip_chord_m: cx.req(r.tip_chord_m, "planform.tip_chord_m", "tip chord in m")?,
        semispan_m: cx.req(r.semispan_m, "planform.semispan_m", "semispan in m")?,
        leading_edge_sweep_deg: cx.req(
            r.leading_edge_sweep_deg,
            "planform.leading_edge_sweep_deg",
            "leading-edge sweep in degrees",
        )?,
    })
}

fn parse_section(cx: &Ctx, r: RawSection) -> Result<Section, CaseError> {
    let kind = cx.req(
        r.kind,
        "section.kind",
        "one of \"parabolic-arc\", \"naca4\", \"table\"",
    )?;
    match kind.as_str() {
        "parabolic-arc" => Ok(Section::ParabolicArc {
            thickness_ratio: cx.req(
                r.thickness_ratio,
                "section.thickness_ratio",
                "thickness over chord",
            )?,
        }),
        "naca4" => {
            let code = cx.req(r.code, "section.code", "four digits such as \"0012\"")?;
            let d: Vec<u32> = code.chars().filter_map(|c| c.to_digit(10)).collect();
            if code.len() != 4 || d.len() != 4 {
                return Err(cx.bad(
                    "section.code",
                    format!("{code:?}"),
                    "must be four digits such as \"0012\"",
                ));
            }
            Ok(Section::Naca4 {
                max_camber: d[0] as f64 / 100.0,
                camber_position: d[1] as f64 / 10.0,
                thickness_ratio: (d[2] * 10 + d[3]) as f64 / 100.0,
                code,
            })
        }
        "table" => {
            let rel = cx.req(r.file, "section.file", "a CSV of x/c, z/c (half-thickness)")?;
            let (shown, text) = cx.read(&rel, "section.file")?;
            let pts = parse_xy_csv(cx, &shown, &text, "section.file")?;
            Ok(Section::Table {
                file: rel,
                half_thickness: pts,
            })
        }
        other => Err(cx.bad(
            "section.kind",
            format!("{other:?}"),
            "must be \"parabolic-arc\", \"naca4\" or \"table\"",
        )),
    }
}

/// Reads numeric CSV rows, skipping `#` comments and one header line of non-numbers.
fn parse_numeric_csv(
    cx: &Ctx,
    shown: &str,
    text: &str,
    field: &str,
) -> Result<(Vec<String>, Vec<Vec<f64>>), CaseError> {
    let mut header = Vec::new();
    let mut rows = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        let nums: Result<Vec<f64>, _> = cells.iter().map(|c| c.parse::<f64>()).collect();
        match nums {
            Ok(v) => {
                if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                    return Err(cx.bad(
                        field,
                        format!("{shown:?}"),
                        format!("line {}: value {x} is not finite", ln + 1),
                    ));
                }
                rows.push(v)
            }
            Err(_) if rows.is_empty() && header.is_empty() => {
                header = cells.iter().map(|s| s.to_string()).collect();
            }
            Err(_) => {
                return Err(cx.bad(
                    field,
                    format!("{shown:?}"),
                    format!("line {}: not a row of numbers: {line:?}", ln + 1),
                ));
            }
        }
    }
    Ok((header, rows))
}

fn parse_xy_csv(
    cx: &Ctx,
    shown: &str,
    text: &str,
    field: &str,
) -> Result<Vec<(f64, f64)>, CaseError> {
    let (_, rows) = parse_numeric_csv(cx, shown, text, field)?;
    rows.iter()
        .enumerate()
        .map(|(i, r)| {
            if r.len() != 2 {
                Err(cx.bad(
                    field,
                    format!("{shown:?}"),
                    format!(
                        "data row {} has {} columns; expected 2 (x/c, z/c)",
                        i + 1,
                        r.len()
                    ),
                ))
            } else {
                Ok((r[0], r[1]))
            }
        })
        .collect()
}

/// Metres per unit of a length-unit name.
fn length_unit_m(unit: &str) -> Option<f64> {
    Some(match unit {
        "m" => 1.0,
        "cm" => 0.01,
        "mm" => 0.001,
        "in" => 0.0254,
        "ft" => 0.3048,
        _ => return None,
    })
}

/// The `[structure]` table: its `kind` names the [`RawStructure`] variant, whose
/// fields serde then reads (a field of the other kind is refused by name).
fn parse_structure(cx: &Ctx, table: toml::Table) -> Result<Structure, CaseError> {
    let kinds = "\"beam\" or \"modes\"";
    match table.get("kind") {
        None => return Err(cx.missing("structure.kind", kinds)),
        Some(toml::Value::String(k)) if RawStructure::KINDS.contains(&k.as_str()) => {}
        Some(other) => return Err(cx.bad("structure.kind", other, format!("must be {kinds}"))),
    }
    let kind = table["kind"].as_str().unwrap_or_default().to_string();
    let read = |t: &toml::Table| toml::Value::Table(t.clone()).try_into::<RawStructure>();
    let raw = read(&table).map_err(|e| {
        let msg = e.message().trim().to_string();
        // serde names an unknown field ("unknown field `x`, expected ..."); a value of
        // the wrong type it does not, so find the one field without which it reads.
        let unknown = msg
            .strip_prefix("unknown field `")
            .and_then(|rest| rest.split_once('`'))
            .map(|(field, _)| field.to_string());
        if let Some(field) = unknown {
            return cx.bad(
                &format!("structure.{field}"),
                "(set)",
                format!("is not a field of kind = {kind:?}"),
            );
        }
        let culprit = table.iter().find(|(k, _)| {
            let mut t = table.clone();
            t.remove(k.as_str());
            k.as_str() != "kind" && read(&t).is_ok()
        });
        match culprit {
            Some((k, v)) => cx.bad(&format!("structure.{k}"), v, msg),
            None => CaseError::Syntax {
                file: cx.file.to_string(),
                reason: format!("[structure]: {msg}"),
            },
        }
    })?;
    match raw {
        RawStructure::Beam(r) => Ok(Structure::Beam(BeamStructure {
            elastic_axis_chord_fraction: cx.req(
                r.elastic_axis_chord_fraction,
                "structure.elastic_axis_chord_fraction",
                "fraction of chord",
            )?,
            center_of_gravity_chord_fraction: cx.req(
                r.center_of_gravity_chord_fraction,
                "structure.center_of_gravity_chord_fraction",
                "fraction of chord",
            )?,
            mass_per_length_kg_m: cx.req(
                r.mass_per_length_kg_m,
                "structure.mass_per_length_kg_m",
                "kg/m",
            )?,
            inertia_about_elastic_axis_kg_m: cx.req(
                r.inertia_about_elastic_axis_kg_m,
                "structure.inertia_about_elastic_axis_kg_m",
                "kg m",
            )?,
            bending_stiffness_n_m2: cx.req(
                r.bending_stiffness_n_m2,
                "structure.bending_stiffness_n_m2",
                "N m^2",
            )?,
            torsion_stiffness_n_m2: cx.req(
                r.torsion_stiffness_n_m2,
                "structure.torsion_stiffness_n_m2",
                "N m^2",
            )?,
            elements: cx.whole(
                cx.req(r.elements, "structure.elements", "number of beam elements")?,
                "structure.elements",
            )?,
            modes: cx.whole(
                cx.req(r.modes, "structure.modes", "number of modes kept")?,
                "structure.modes",
            )?,
            structural_damping_g: r.structural_damping_g.unwrap_or(0.0),
        })),
        RawStructure::Modes(r) => {
            let rel = cx.req(
                r.file,
                "structure.file",
                "a CSV of x, y, and one deflection column per mode",
            )?;
            let unit = cx.req(
                r.length_unit,
                "structure.length_unit",
                "the length unit of the CSV: m, cm, mm, in or ft",
            )?;
            let scale = length_unit_m(&unit).ok_or_else(|| {
                cx.bad(
                    "structure.length_unit",
                    format!("{unit:?}"),
                    "must be one of \"m\", \"cm\", \"mm\", \"in\", \"ft\"",
                )
            })?;
            let freqs = cx.req(
                r.frequencies_hz,
                "structure.frequencies_hz",
                "natural frequency of each mode, Hz",
            )?;
            let masses = cx.req(
                r.generalized_masses_kg_m2,
                "structure.generalized_masses_kg_m2",
                "generalised mass of each mode, kg m^2",
            )?;
            if !freqs.is_empty() && masses.len() != freqs.len() {
                return Err(cx.bad(
                    "structure.generalized_masses_kg_m2",
                    format!("{} values", masses.len()),
                    format!("must give one per frequency ({})", freqs.len()),
                ));
            }
            let n = match cx.opt_whole(r.modes, "structure.modes")? {
                Some(k) if k < 1 || k > freqs.len() => {
                    return Err(cx.bad(
                        "structure.modes",
                        k,
                        format!(
                            "must be a whole number from 1 to {} (the frequencies given)",
                            freqs.len()
                        ),
                    ))
                }
                Some(k) => k,
                None => freqs.len(),
            };
            let (shown, text) = cx.read(&rel, "structure.file")?;
            let (_, rows) = parse_numeric_csv(cx, &shown, &text, "structure.file")?;
            if rows.len() < 3 || rows.len() > limits::MAX_TABLE_POINTS {
                return Err(cx.bad(
                    "structure.file",
                    format!("{rel:?}"),
                    format!(
                        "{shown} has {} points; 3 to {} are needed",
                        rows.len(),
                        limits::MAX_TABLE_POINTS
                    ),
                ));
            }
            let mut points = Vec::with_capacity(rows.len());
            let mut defl = vec![Vec::with_capacity(rows.len()); n];
            for (i, row) in rows.iter().enumerate() {
                if row.len() < 2 + freqs.len() {
                    return Err(cx.bad(
                        "structure.file",
                        format!("{rel:?}"),
                        format!(
                            "data row {} has {} columns; expected x, y and {} mode columns",
                            i + 1,
                            row.len(),
                            freqs.len()
                        ),
                    ));
                }
                points.push((row[0] * scale, row[1] * scale));
                for m in 0..n {
                    defl[m].push(row[2 + m] * scale);
                }
            }
            Ok(Structure::Modes(ModeTable {
                file: rel,
                frequencies_hz: freqs[..n].to_vec(),
                generalized_masses_kg_m2: masses.iter().take(n).copied().collect(),
                points_m: points,
                deflections_m: defl,
                structural_damping_g: r.structural_damping_g.unwrap_or(0.0),
            }))
        }
    }
}

fn parse_flow(cx: &Ctx, r: RawFlow) -> Result<Flow, CaseError> {
    let gamma = r.gamma.unwrap_or(1.4);
    let alpha_deg = r.alpha_deg.unwrap_or(0.0);
    if let Some(a) = &r.atmosphere {
        if a != "isa" {
            return Err(cx.bad(
                "flow.atmosphere",
                format!("{a:?}"),
                "must be \"isa\" (the ISO 2533 standard atmosphere, matched point)",
            ));
        }
        if r.velocity_m_s.is_some() || r.speed_of_sound_m_s.is_some() {
            return Err(cx.bad(
                "flow.atmosphere",
                format!("{a:?}"),
                "the atmosphere gives the velocity: drop velocity_m_s and speed_of_sound_m_s",
            ));
        }
        return Ok(Flow {
            gamma,
            alpha_deg,
            velocity: VelocityRule::StandardAtmosphere,
        });
    }
    let velocity = match (r.velocity_m_s, r.speed_of_sound_m_s) {
        (Some(_), Some(_)) => {
            return Err(cx.bad(
                "flow.speed_of_sound_m_s",
                "(set together with velocity_m_s)",
                "give either a fixed velocity_m_s or a speed_of_sound_m_s, not both",
            ))
        }
        (Some(v), None) => VelocityRule::Fixed { velocity_m_s: v },
        (None, Some(a)) => VelocityRule::FromMach {
            speed_of_sound_m_s: a,
        },
        (None, None) => {
            return Err(cx.missing(
                "flow.velocity_m_s",
                "give velocity_m_s (fixed), speed_of_sound_m_s (V = M a) or atmosphere = \"isa\" (matched point)",
            ))
        }
    };
    Ok(Flow {
        gamma,
        alpha_deg,
        velocity,
    })
}

fn parse_sweep(cx: &Ctx, r: RawSweep) -> Result<SweepPlan, CaseError> {
    let machs = cx.req(r.machs, "sweep.machs", "list of Mach numbers")?;
    Ok(SweepPlan {
        machs: machs.into_iter().map(Mach::unchecked).collect(),
        q_min_pa: cx.req(r.q_min_pa, "sweep.q_min_pa", "lowest dynamic pressure, Pa")?,
        q_max_pa: cx.req(r.q_max_pa, "sweep.q_max_pa", "highest dynamic pressure, Pa")?,
        q_rel_tolerance: r.q_rel_tolerance.unwrap_or(0.01),
        max_runs_per_mach: cx
            .opt_whole(r.max_runs_per_mach, "sweep.max_runs_per_mach")?
            .unwrap_or(16),
    })
}

fn parse_run(cx: &Ctx, r: RawRun) -> Result<RunPlan, CaseError> {
    Ok(RunPlan {
        initial_q: r.initial_q.unwrap_or_else(|| vec![0.0254]),
        initial_qdot: r.initial_qdot.unwrap_or_default(),
        cycles: r.cycles.unwrap_or(8.0),
        steps_per_period: cx
            .opt_whole(r.steps_per_period, "run.steps_per_period")?
            .unwrap_or(64),
        steps: cx.opt_whole(r.steps, "run.steps")?,
        time_step_s: r.time_step_s,
        sample_stride: cx
            .opt_whole(r.sample_stride, "run.sample_stride")?
            .unwrap_or(1),
    })
}

fn parse_tsd(cx: &Ctx, r: RawTsd) -> Result<TsdPlan, CaseError> {
    let grid = match r.grid {
        None => TsdGrid::Paper,
        Some(g) => g
            .parse::<TsdGrid>()
            .map_err(|e| cx.bad("tsd.grid", format!("{g:?}"), e))?,
    };
    Ok(TsdPlan {
        grid,
        cross_terms: r.cross_terms.unwrap_or(true),
        time_step: r.time_step.unwrap_or(0.1),
        steady_max_steps: cx
            .opt_whole(r.steady_max_steps, "tsd.steady_max_steps")?
            .unwrap_or(2000),
        steady_tolerance: r.steady_tolerance.unwrap_or(1e-6),
    })
}

// ---------------------------------------------------------------------------------
// The one check of a case's values.

impl Case {
    /// Checks every value of the case: each count within [`limits`], each table
    /// consistent, each number finite and within its physical range. The one check of
    /// a case: [`Case::from_toml_str`] runs it after parsing, the codec after decoding
    /// a [`crate::wire::CaseData`]. Fields are named as in the case file (`sweep.machs[1]`,
    /// `envelope.q_pa[0]`); data read from the files a case names under their own
    /// names (`structure.points_m`, `structure.deflections_m[k]`).
    pub fn check(&self) -> Result<(), ValidationError> {
        check_name(&self.name)?;
        check_planform(&self.planform)?;
        check_section(&self.section)?;
        check_structure(&self.structure, &self.planform)?;
        let modes = self.structure.mode_count();
        check_flow(&self.flow)?;
        check_sweep(&self.sweep)?;
        check_run(&self.run, modes)?;
        check_tsd(&self.tsd)?;
        if let Some(e) = &self.flight.envelope {
            check_envelope(e)?;
        }
        if let Some(r) = &self.flight.speed_index {
            check_speed_index(r, modes)?;
        }
        Ok(())
    }
}

fn check_name(name: &str) -> VResult {
    crate::keys::check_chunk("case name", name).map_err(|_| {
        bad(
            "name",
            format!("{name:?}"),
            "use 1 to 96 letters, digits, '-', '_' or '.' (it names output files and bus keys)",
        )
    })
}

fn check_planform(p: &Planform) -> VResult {
    positive("planform.root_chord_m", p.root_chord_m, "root chord in m")?;
    positive("planform.tip_chord_m", p.tip_chord_m, "tip chord in m")?;
    positive("planform.semispan_m", p.semispan_m, "semispan in m")?;
    range(
        "planform.leading_edge_sweep_deg",
        p.leading_edge_sweep_deg,
        -60.0,
        70.0,
        "sweep angle in degrees",
    )?;
    if p.tip_chord_m > 2.0 * p.root_chord_m {
        return Err(bad(
            "planform.tip_chord_m",
            p.tip_chord_m,
            format!(
                "more than twice the root chord {} m: inverse taper this strong is not supported",
                p.root_chord_m
            ),
        ));
    }
    Ok(())
}

/// Largest thickness over chord of a section (small-disturbance theory).
const MAX_THICKNESS_RATIO: f64 = 0.25;

fn check_section(s: &Section) -> VResult {
    let thin = "a thin section: small-disturbance theory";
    match s {
        Section::ParabolicArc { thickness_ratio } => {
            positive("section.thickness_ratio", *thickness_ratio, thin)?;
            range(
                "section.thickness_ratio",
                *thickness_ratio,
                0.0,
                MAX_THICKNESS_RATIO,
                thin,
            )
        }
        Section::Naca4 {
            code,
            max_camber,
            camber_position,
            thickness_ratio,
        } => {
            let digits: Vec<u32> = code.chars().filter_map(|c| c.to_digit(10)).collect();
            if code.len() != 4 || digits.len() != 4 {
                return Err(bad(
                    "section.code",
                    format!("{code:?}"),
                    "must be four digits such as \"0012\"",
                ));
            }
            let (m, p, t) = (
                digits[0] as f64 / 100.0,
                digits[1] as f64 / 10.0,
                (digits[2] * 10 + digits[3]) as f64 / 100.0,
            );
            if (*max_camber, *camber_position, *thickness_ratio) != (m, p, t) {
                return Err(bad(
                    "section.code",
                    format!("{code:?}"),
                    format!("says camber {m}, position {p}, thickness {t}, not {max_camber}, {camber_position}, {thickness_ratio}"),
                ));
            }
            if t <= 0.0 || t > MAX_THICKNESS_RATIO {
                return Err(bad(
                    "section.code",
                    format!("{code:?}"),
                    "thickness must be 1 to 25 % of chord",
                ));
            }
            if (m > 0.0) != (p > 0.0) {
                return Err(bad(
                    "section.code",
                    format!("{code:?}"),
                    "camber and its position must both be zero or both be set",
                ));
            }
            Ok(())
        }
        Section::Table {
            file,
            half_thickness: pts,
        } => {
            let field = "section.file";
            let shown = format!("{file:?}");
            text(field, file)?;
            if pts.len() < 3 || pts.len() > limits::MAX_TABLE_POINTS {
                return Err(bad(
                    field,
                    &shown,
                    format!(
                        "{file} has {} points; 3 to {} are needed",
                        pts.len(),
                        limits::MAX_TABLE_POINTS
                    ),
                ));
            }
            if let Some((i, p)) = pts
                .iter()
                .enumerate()
                .find(|(_, p)| !(p.0.is_finite() && p.1.is_finite()))
            {
                return Err(bad(
                    field,
                    &shown,
                    format!("{file}: point {} ({}, {}) is not finite", i + 1, p.0, p.1),
                ));
            }
            for (i, w) in pts.windows(2).enumerate() {
                if w[1].0 <= w[0].0 {
                    return Err(bad(
                        field,
                        &shown,
                        format!(
                            "{file}: x/c must increase strictly (row {} has {} after {})",
                            i + 2,
                            w[1].0,
                            w[0].0
                        ),
                    ));
                }
            }
            let (x0, x1) = (pts[0].0, pts[pts.len() - 1].0);
            if x0.abs() > 1e-9 || (x1 - 1.0).abs() > 1e-9 {
                return Err(bad(
                    field,
                    &shown,
                    format!("{file}: x/c must run from 0 to 1, found {x0} to {x1}"),
                ));
            }
            if let Some(p) = pts.iter().find(|p| p.1 < 0.0 || p.1 > 0.15) {
                return Err(bad(
                    field,
                    &shown,
                    format!(
                        "{file}: half-thickness z/c = {} at x/c = {} is outside [0, 0.15]",
                        p.1, p.0
                    ),
                ));
            }
            Ok(())
        }
    }
}

/// Largest structural damping coefficient g (Eq. 27): g = 0.5 is a damping ratio of
/// 0.25 in every mode, far above any structure's.
const MAX_STRUCTURAL_DAMPING_G: f64 = 0.5;

fn check_structure(s: &Structure, planform: &Planform) -> VResult {
    range(
        "structure.structural_damping_g",
        s.structural_damping_g(),
        0.0,
        MAX_STRUCTURAL_DAMPING_G,
        "structural damping coefficient g",
    )?;
    match s {
        Structure::Beam(b) => {
            let chord = "fraction of chord aft of the leading edge";
            let (ea, cg) = (
                b.elastic_axis_chord_fraction,
                b.center_of_gravity_chord_fraction,
            );
            range("structure.elastic_axis_chord_fraction", ea, 0.0, 1.0, chord)?;
            range(
                "structure.center_of_gravity_chord_fraction",
                cg,
                0.0,
                1.0,
                chord,
            )?;
            let m = b.mass_per_length_kg_m;
            let ia = b.inertia_about_elastic_axis_kg_m;
            positive("structure.mass_per_length_kg_m", m, "kg/m")?;
            positive("structure.inertia_about_elastic_axis_kg_m", ia, "kg m")?;
            positive(
                "structure.bending_stiffness_n_m2",
                b.bending_stiffness_n_m2,
                "N m^2",
            )?;
            positive(
                "structure.torsion_stiffness_n_m2",
                b.torsion_stiffness_n_m2,
                "N m^2",
            )?;
            // Positive definiteness of the section mass matrix: I_ea > m x_theta^2.
            let x_theta = (cg - ea) * planform.root_chord_m;
            if ia <= m * x_theta * x_theta {
                return Err(bad(
                    "structure.inertia_about_elastic_axis_kg_m",
                    ia,
                    format!("must exceed m x_cg^2 = {:.4} kg m (the inertia of the mass offset alone); the section mass matrix is not positive definite", m * x_theta * x_theta),
                ));
            }
            count("structure.elements", b.elements, 1, limits::MAX_ELEMENTS)?;
            count("structure.modes", b.modes, 1, limits::MAX_MODES)?;
            if b.modes > 2 * b.elements {
                let e = b.elements;
                return Err(bad(
                    "structure.modes",
                    b.modes,
                    format!("more than the 2 x {e} = {} bending and torsion modes that {e} elements can resolve", 2 * e),
                ));
            }
            Ok(())
        }
        Structure::Modes(t) => {
            text("structure.file", &t.file)?;
            let n = t.frequencies_hz.len();
            if n == 0 || n > limits::MAX_MODES {
                return Err(bad(
                    "structure.frequencies_hz",
                    format!("{n} values"),
                    format!("give 1 to {} frequencies", limits::MAX_MODES),
                ));
            }
            for (i, f) in t.frequencies_hz.iter().enumerate() {
                positive(
                    &format!("structure.frequencies_hz[{i}]"),
                    *f,
                    "a frequency in Hz",
                )?;
            }
            if t.generalized_masses_kg_m2.len() != n {
                return Err(bad(
                    "structure.generalized_masses_kg_m2",
                    format!("{} values", t.generalized_masses_kg_m2.len()),
                    format!("must give one per frequency ({n})"),
                ));
            }
            for (i, m) in t.generalized_masses_kg_m2.iter().enumerate() {
                positive(
                    &format!("structure.generalized_masses_kg_m2[{i}]"),
                    *m,
                    "a mass in kg m^2",
                )?;
            }
            let pts = t.points_m.len();
            if !(3..=limits::MAX_TABLE_POINTS).contains(&pts) {
                return Err(bad(
                    "structure.points_m",
                    format!("{pts} points"),
                    format!(
                        "{} gives {pts} points; 3 to {} are needed",
                        t.file,
                        limits::MAX_TABLE_POINTS
                    ),
                ));
            }
            for (i, (x, y)) in t.points_m.iter().enumerate() {
                finite(&format!("structure.points_m[{i}].x"), *x)?;
                finite(&format!("structure.points_m[{i}].y"), *y)?;
            }
            if t.deflections_m.len() != n {
                return Err(bad(
                    "structure.deflections_m",
                    format!("{} modes", t.deflections_m.len()),
                    format!("must have one row per frequency ({n})"),
                ));
            }
            for (k, row) in t.deflections_m.iter().enumerate() {
                if row.len() != pts {
                    return Err(bad(
                        format!("structure.deflections_m[{k}]"),
                        format!("{} values", row.len()),
                        format!("must have one value per point ({pts})"),
                    ));
                }
                for (i, x) in row.iter().enumerate() {
                    finite(&format!("structure.deflections_m[{k}][{i}]"), *x)?;
                }
            }
            Ok(())
        }
    }
}

fn check_flow(f: &Flow) -> VResult {
    range("flow.gamma", f.gamma, 1.01, 2.0, "ratio of specific heats")?;
    range(
        "flow.alpha_deg",
        f.alpha_deg,
        -limits::MAX_ALPHA_DEG,
        limits::MAX_ALPHA_DEG,
        "small-disturbance angle of attack, degrees",
    )?;
    match f.velocity {
        VelocityRule::Fixed { velocity_m_s } => positive("flow.velocity_m_s", velocity_m_s, "m/s"),
        VelocityRule::FromMach { speed_of_sound_m_s } => {
            positive("flow.speed_of_sound_m_s", speed_of_sound_m_s, "m/s")
        }
        VelocityRule::StandardAtmosphere => Ok(()),
    }
}

/// A list of Mach numbers: 1 to [`limits::MAX_MACHS`], each a [`Mach`]; `increasing`:
/// strictly.
fn check_machs(field: &str, machs: &[Mach], increasing: bool) -> VResult {
    if machs.is_empty() || machs.len() > limits::MAX_MACHS {
        return Err(bad(
            field,
            format!("{} values", machs.len()),
            format!("give 1 to {} Mach numbers", limits::MAX_MACHS),
        ));
    }
    for (i, m) in machs.iter().enumerate() {
        let f = format!("{field}[{i}]");
        Mach::check(&f, m.get())?;
        if increasing && i > 0 && m.get() <= machs[i - 1].get() {
            return Err(bad(f, m.get(), "Mach numbers must increase strictly"));
        }
    }
    Ok(())
}

fn check_sweep(s: &SweepPlan) -> VResult {
    check_machs("sweep.machs", &s.machs, false)?;
    positive("sweep.q_min_pa", s.q_min_pa, "lowest dynamic pressure, Pa")?;
    positive("sweep.q_max_pa", s.q_max_pa, "highest dynamic pressure, Pa")?;
    if s.q_max_pa <= s.q_min_pa {
        return Err(bad(
            "sweep.q_max_pa",
            s.q_max_pa,
            format!("must exceed q_min_pa = {}", s.q_min_pa),
        ));
    }
    range(
        "sweep.q_rel_tolerance",
        s.q_rel_tolerance,
        1e-6,
        0.5,
        "relative bracket width",
    )?;
    count(
        "sweep.max_runs_per_mach",
        s.max_runs_per_mach,
        2,
        limits::MAX_RUNS_PER_MACH,
    )
}

fn check_run(r: &RunPlan, modes: usize) -> VResult {
    for (field, v) in [
        ("run.initial_q", &r.initial_q),
        ("run.initial_qdot", &r.initial_qdot),
    ] {
        if v.len() > modes {
            return Err(bad(
                field,
                format!("{} values", v.len()),
                format!("more values than the {modes} modes kept"),
            ));
        }
        let max = limits::MAX_INITIAL;
        for (i, x) in v.iter().enumerate() {
            range(
                &format!("{field}[{i}]"),
                *x,
                -max,
                max,
                "generalised coordinate",
            )?;
        }
    }
    if r.initial_q.iter().chain(&r.initial_qdot).all(|x| *x == 0.0) {
        return Err(bad(
            "run.initial_q",
            format!("{:?}", r.initial_q),
            "the initial condition is at rest: give some mode a deflection or velocity",
        ));
    }
    range(
        "run.cycles",
        r.cycles,
        1.0,
        1000.0,
        "cycles of the lowest mode",
    )?;
    count("run.steps_per_period", r.steps_per_period, 8, 100_000)?;
    if let Some(n) = r.steps {
        count("run.steps", n, 10, limits::MAX_STEPS as usize)?;
    }
    if let Some(dt) = r.time_step_s {
        positive("run.time_step_s", dt, "time step in seconds")?;
        range("run.time_step_s", dt, 1e-9, 1.0, "time step in seconds")?;
    }
    count(
        "run.sample_stride",
        r.sample_stride,
        1,
        limits::MAX_STRIDE as usize,
    )
}

fn check_tsd(t: &TsdPlan) -> VResult {
    positive("tsd.time_step", t.time_step, "nondimensional time step")?;
    range(
        "tsd.time_step",
        t.time_step,
        1e-4,
        2.0,
        "nondimensional time step",
    )?;
    count(
        "tsd.steady_max_steps",
        t.steady_max_steps,
        1,
        limits::MAX_STEADY_STEPS,
    )?;
    range(
        "tsd.steady_tolerance",
        t.steady_tolerance,
        1e-14,
        1.0,
        "relative residual",
    )
}

fn check_envelope(e: &Envelope) -> VResult {
    check_machs("envelope.mach", &e.machs, true)?;
    let field = match e.limit {
        EnvelopeLimit::DynamicPressurePa => "envelope.q_pa",
        EnvelopeLimit::AltitudeM => "envelope.altitude_m",
    };
    if e.values.len() != e.machs.len() {
        return Err(bad(
            field,
            format!("{} values", e.values.len()),
            format!("give one per envelope.mach ({})", e.machs.len()),
        ));
    }
    for (i, v) in e.values.iter().enumerate() {
        let f = format!("{field}[{i}]");
        match e.limit {
            EnvelopeLimit::DynamicPressurePa => positive(&f, *v, "dynamic pressure in Pa")?,
            // The table of the standard atmosphere (flutter_engine::atmosphere).
            EnvelopeLimit::AltitudeM => range(
                &f,
                *v,
                -2000.0,
                32_000.0,
                "geometric altitude in m, -2 km to 32 km",
            )?,
        }
    }
    Ok(())
}

fn check_speed_index(r: &SpeedIndexReference, modes: usize) -> VResult {
    if r.torsion_mode >= modes {
        return Err(bad(
            "speed_index.torsion_mode",
            r.torsion_mode + 1,
            format!("must name one of the structure's {modes} modes (1 to {modes})"),
        ));
    }
    positive(
        "speed_index.reference_volume_m3",
        r.volume_m3,
        "reference volume of the mass ratio, m^3",
    )?;
    positive(
        "speed_index.mass_kg",
        r.mass_kg,
        "mass of the wing panel, kg",
    )?;
    positive(
        "speed_index.semichord_m",
        r.semichord_m,
        "reference semichord, m",
    )
}

#[cfg(test)]
#[path = "case_tests.rs"]
mod tests;

/// FNV-1a 64 (defined in [`crate::digest`]; here for the callers of its old place).
pub use crate::digest::fnv1a64;

impl Case {
    /// The case's identity: FNV-1a 64 of its canonical bincode encoding (standard
    /// configuration). Equal cases hash equally on every machine. It names the case on
    /// the bus (`wire::Job::case_hash`, `keys::case`), its steady flows (files and the
    /// engine's `SteadyCache`) and, as [`Case::content_hash`], its sweeps' journals. An
    /// identifier, not a security measure.
    pub fn content_hash_u64(&self) -> u64 {
        // Plain data always encodes; an empty body would only give a useless hash.
        let bytes =
            bincode::serde::encode_to_vec(self, bincode::config::standard()).unwrap_or_default();
        crate::digest::fnv1a64(&bytes)
    }

    /// [`Case::content_hash_u64`] as 16 hex digits.
    pub fn content_hash(&self) -> String {
        format!("{:016x}", self.content_hash_u64())
    }
}
