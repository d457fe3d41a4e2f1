//! The case input file (TOML): `[pair]` + `[material]` (or `pair = "file.toml"`), and the
//! dynamic tables `[dynamics]`, `[operating]`, `[excitation]`, `[initial]`, `[integration]`,
//! `[stiffness]`. Every table uses `deny_unknown_fields`, so a typo is an error, not a default.
//! A pair file (`sweeps/pairs/*.toml`) is a case file with only `[pair]` and `[material]`.

use crate::error::{Error, Result};
use crate::geometry::{MaterialSpec, PairSpec};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The whole case file.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseSpec {
    /// The gear pair, inline or as a path to a pair file (relative to this file).
    pub pair: Option<PairRef>,
    /// Material; default steel (or the referenced pair file's material).
    pub material: Option<MaterialSpec>,
    /// Mass / inertia / natural frequency and damping.
    #[serde(default)]
    pub dynamics: DynamicsSpec,
    /// Speed, load and backlash.
    #[serde(default)]
    pub operating: OperatingSpec,
    /// Static transmission error.
    #[serde(default)]
    pub excitation: ExcitationSpec,
    /// Initial state.
    #[serde(default)]
    pub initial: InitialSpec,
    /// Time-step and window settings.
    #[serde(default)]
    pub integration: IntegrationSpec,
    /// Which mesh-stiffness model drives the dynamics.
    #[serde(default)]
    pub stiffness: StiffnessSpec,
    /// ISO 6336-1 Method B inputs for the `kv_iso6336` columns (none: those cells are empty).
    #[serde(default)]
    pub iso6336: Option<super::iso_kv::Iso6336Spec>,
    /// Profile modifications (tip/root relief); default: the referenced pair file's, or none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub modification: Option<crate::stiffness::ModificationSpec>,
    /// Shafts, drive inertias and bearings around the mesh (none: the seed's SDOF).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub system: Option<super::system::SystemSpec>,
    /// Tooth friction (none: frictionless, today's model).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction: Option<super::friction::FrictionSpec>,
}

/// `pair = "pairs/gp1.toml"` or an inline `[pair]` table.
///
/// Deserialised by the TOML value's type (a string is a path, a table the inline pair), not
/// as an untagged enum: an error inside `[pair]` then names its key (`pair.teeth`, an unknown
/// key) instead of "did not match any variant".
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum PairRef {
    /// Path of a pair file, relative to the file that names it.
    Path(PathBuf),
    /// The pair written inline.
    Inline(PairSpec),
}

impl<'de> Deserialize<'de> for PairRef {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = PairRef;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a [pair] table or the path of a pair file (pair = \"pairs/gp1.toml\")")
            }
            fn visit_str<E: serde::de::Error>(self, s: &str) -> std::result::Result<PairRef, E> {
                if s.is_empty() {
                    return Err(E::invalid_value(serde::de::Unexpected::Str(s), &self));
                }
                Ok(PairRef::Path(PathBuf::from(s)))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                map: A,
            ) -> std::result::Result<PairRef, A::Error> {
                PairSpec::deserialize(serde::de::value::MapAccessDeserializer::new(map))
                    .map(PairRef::Inline)
            }
        }
        d.deserialize_any(V)
    }
}

/// `[dynamics]`. Exactly one of `natural_frequency_hz`, `equivalent_mass_kg`, `inertia_kg_m2`
/// may be given; none means solid steel blanks of the pair's geometry and bores.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DynamicsSpec {
    /// Damping ratio ξ of eq. (8); default 0.12 (the seed paper's value).
    pub damping_ratio: Option<f64>,
    /// Meshing resonance frequency f_n \[Hz\]; m_e is then derived from f_n and k_m (eq. 9).
    pub natural_frequency_hz: Option<f64>,
    /// Equivalent mass m_e along the line of action \[kg\].
    pub equivalent_mass_kg: Option<f64>,
    /// Mass moments of inertia \[J1, J2\] \[kg·m²\].
    pub inertia_kg_m2: Option<[f64; 2]>,
}

/// The seed paper's damping ratio ξ = 0.12, used when `[dynamics] damping_ratio` is absent.
pub const DEFAULT_DAMPING_RATIO: f64 = 0.12;

/// `[operating]`. Exactly one speed: `pinion_speed_rad_s`, `pinion_speed_rpm` or `speed_ratio`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OperatingSpec {
    /// Pinion speed ω1 \[rad/s\].
    pub pinion_speed_rad_s: Option<f64>,
    /// Pinion speed n1 \[rpm\].
    pub pinion_speed_rpm: Option<f64>,
    /// Mesh frequency / natural frequency Ω (= ISO 6336's resonance ratio N).
    pub speed_ratio: Option<f64>,
    /// Transmitted load per face width F_n/b \[N/mm\], along the line of action; default 10.
    /// At most one of `load_n_per_mm`, `pinion_torque_nm`, `power_kw`.
    pub load_n_per_mm: Option<f64>,
    /// Pinion torque T1 \[N·m\]: F_n/b = T1/(r_b1·b) (r_b1 the transverse base radius).
    pub pinion_torque_nm: Option<f64>,
    /// Transmitted power P \[kW\] at the pinion: T1 = P/ω1.
    pub power_kw: Option<f64>,
    /// Total backlash δ along the line of action \[µm\]; default: the geometric backlash of the
    /// pair's centre distance (0 at the zero-backlash centre distance).
    pub backlash_um: Option<f64>,
}

/// `[excitation]`: unloaded static transmission error e(t).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExcitationSpec {
    /// Amplitude of a harmonic STE at the mesh frequency, e(φ) = A·cos(2πφ) \[µm\]; default 0.
    pub ste_amplitude_um: Option<f64>,
    /// CSV with columns `mesh_phase,pair1_um[,pair2_um,pair3_um]`: STE per tooth-pair slot over
    /// the mesh cycle (relative to this file).
    pub ste_table: Option<PathBuf>,
}

/// `[initial]`: default static deflection F_n/k(0), at rest.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    /// Initial dynamic transmission error x_d(0) \[µm\].
    pub dte_um: Option<f64>,
    /// Initial velocity ẋ_d(0) \[mm/s\].
    pub dte_velocity_mm_s: Option<f64>,
}

/// `[integration]`. Defaults resolve both the mesh period and the natural period.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegrationSpec {
    /// RK4 steps per mesh period M (integer, so phases are exact); default: see
    /// [`crate::model::default_steps_per_mesh`].
    pub steps_per_mesh: Option<u32>,
    /// Mesh cycles discarded before the metrics are recorded; default 200.
    pub transient_mesh_cycles: Option<u32>,
    /// Mesh cycles over which the metrics are accumulated; default 100.
    pub record_mesh_cycles: Option<u32>,
    /// Poincaré samples of x_d (mesh phase 0, end of the record window) reported per point:
    /// `simulate --json` `poincare_um`; default 32, at most 64 (the ring every lane keeps).
    pub poincare_samples: Option<u32>,
}

impl IntegrationSpec {
    /// `poincare_samples`, checked (1..=64; default 32).
    pub fn poincare_count(&self) -> crate::error::Result<usize> {
        use super::{DEFAULT_POINCARE_SAMPLES, MAX_POINCARE_SAMPLES};
        match self.poincare_samples {
            None => Ok(DEFAULT_POINCARE_SAMPLES),
            Some(n) if n >= 1 && n as usize <= MAX_POINCARE_SAMPLES => Ok(n as usize),
            Some(n) => Err(crate::error::Error::input(
                "integration.poincare_samples",
                n,
                format!("must be 1..={MAX_POINCARE_SAMPLES}"),
            )),
        }
    }
}

/// `[stiffness]`: where k(t) comes from.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StiffnessSpec {
    /// `"analytical"` (default: the potential-energy model of the pair), `"constant"` or `"table"`.
    #[serde(default)]
    pub model: StiffnessModel,
    /// Constant mesh stiffness \[N/µm\] (`model = "constant"`).
    pub mean_n_per_um: Option<f64>,
    /// CSV in the format of `gearsweep stiffness --table` (`model = "table"`), relative to this file.
    pub table: Option<PathBuf>,
}

/// The choice of mesh-stiffness model.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StiffnessModel {
    /// The paper's improved analytical model (potential energy + fillet foundation + Hertz).
    #[default]
    Analytical,
    /// A constant stiffness `mean_n_per_um`.
    Constant,
    /// A tabulated cycle from a CSV file.
    Table,
}

/// Checks `check(doc0 with every override)`; when that fails with a form error but `doc0`
/// alone passes, the first override that makes it fail is blamed: an input error of `--set`
/// with the override as written and the parser's message.
pub fn blame_sets(
    doc0: &toml::Value,
    sets: &[String],
    apply: impl Fn(&mut toml::Value, &[String]) -> Result<()>,
    check: impl Fn(toml::Value) -> Result<()>,
) -> Result<()> {
    let mut all = doc0.clone();
    apply(&mut all, sets)?;
    let Err(e) = check(all) else {
        return Ok(());
    };
    if sets.is_empty() || check(doc0.clone()).is_err() {
        return Err(e);
    }
    for n in 1..=sets.len() {
        let mut d = doc0.clone();
        apply(&mut d, &sets[..n])?;
        if let Err(e) = check(d) {
            let message = match e {
                Error::Parse { message, .. } => message,
                // A form error names its file; here the `--set` is to blame, not the file.
                Error::Input { field, value, rule } => {
                    let rule = match rule.rfind(" (in ") {
                        Some(i) if rule.ends_with(')') => rule[..i].to_string(),
                        _ => rule,
                    };
                    format!("{field} = {value}: {rule}")
                }
                other => other.to_string(),
            };
            return Err(Error::input(
                "--set",
                sets[n - 1].escape_debug(),
                message
                    .trim()
                    .replace("\nin `", " (in `")
                    .replace('\n', " ")
                    + if message.contains("\nin `") { ")" } else { "" },
            ));
        }
    }
    Err(e)
}

/// A parsed case file with the directory its relative paths are resolved against.
#[derive(Debug, Clone)]
pub struct CaseFile {
    /// The parsed specification (after `--set` overrides).
    pub spec: CaseSpec,
    /// Directory of the file (for relative paths).
    pub base_dir: PathBuf,
    /// The file's path, for messages.
    pub path: PathBuf,
}

/// Reads the file a command was given (its `FILE` argument): as [`read_toml_value`], with a
/// missing file an input error naming `FILE`.
pub fn read_command_file(path: &Path) -> Result<toml::Value> {
    read_toml_value(path).map_err(|e| match e {
        Error::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => Error::input(
            "FILE",
            path.display(),
            format!(
                "no such file ({source}): give the path of an existing case or sweep file (.toml)"
            ),
        ),
        other => other,
    })
}

/// Reads a TOML file into a generic value.
pub fn read_toml_value(path: &Path) -> Result<toml::Value> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    toml::from_str::<toml::Value>(&text).map_err(|e| Error::Parse {
        path: path.into(),
        message: e.to_string(),
    })
}

/// Resolves a bare `--set` name (`backlash_um`) and its value to the dotted path it means
/// (`operating.backlash_um`), or says why not. The sweep layer's key registry provides it
/// (`crate::sweep::keys::bare_set_key`), so `--set` accepts the bare names `[sweep]` accepts.
pub type BareKeys<'a> = &'a dyn Fn(&str, &toml::Value) -> std::result::Result<&'static str, String>;

/// The names a case (or sweep) document has at its top level: a `--set` key without a dot
/// that is one of these is a top-level key, not a bare name.
pub const TOP_LEVEL: [&str; 11] = [
    "pair",
    "material",
    "dynamics",
    "operating",
    "excitation",
    "initial",
    "integration",
    "stiffness",
    "sweep",
    "output",
    "friction",
];

/// Keys of which a file gives exactly one: a `--set` of one replaces the others of its group
/// (`--set operating.speed_ratio=0.9` replaces the file's `pinion_speed_rad_s`).
const ONE_OF: [(&str, &[&str]); 3] = [
    (
        "operating",
        &["pinion_speed_rad_s", "pinion_speed_rpm", "speed_ratio"],
    ),
    (
        "operating",
        &["load_n_per_mm", "pinion_torque_nm", "power_kw"],
    ),
    (
        "dynamics",
        &[
            "natural_frequency_hz",
            "equivalent_mass_kg",
            "inertia_kg_m2",
        ],
    ),
];

/// Applies `--set key=value` overrides (dotted paths; the value is parsed as TOML, falling
/// back to a string) to a TOML document, without bare names and without a pair file to inline
/// (see [`apply_overrides_in`]).
pub fn apply_overrides(doc: &mut toml::Value, sets: &[String]) -> Result<()> {
    apply_overrides_in(doc, sets, None, &dotted_only).map(|_| ())
}

/// The [`BareKeys`] that accepts no bare name.
pub fn dotted_only(key: &str, _: &toml::Value) -> std::result::Result<&'static str, String> {
    Err(format!(
        "`{key}` is not a dotted path: write table.key, e.g. operating.backlash_um"
    ))
}

/// Applies `--set key=value` overrides to the document read from `file`:
///
/// * `key` is a dotted path (`operating.load_n_per_mm`, `pair.profile_shift[1]` for one element)
///   or a bare name that `bare` resolves (`backlash_um`);
/// * a `pair.*` key on a document that names a pair file (`pair = "pairs/gp1.toml"`) first
///   writes that file's `[pair]` (and its `[material]`, unless the document has one) inline;
/// * setting one of a one-of group (the speed in `[operating]`, the mass in `[dynamics]`)
///   removes the group's other keys, so the override replaces the file's value whatever its unit;
/// * the value is one line of TOML (a newline is refused, not truncated); text that is not TOML
///   is taken as a string.
///
/// Every mistake is blamed on `--set` and the override as written. Returns the dotted path
/// each override set.
pub fn apply_overrides_in(
    doc: &mut toml::Value,
    sets: &[String],
    file: Option<&Path>,
    bare: BareKeys,
) -> Result<Vec<String>> {
    let mut paths = Vec::with_capacity(sets.len());
    for s in sets {
        let blame = |rule: String| Error::input("--set", s.escape_debug(), rule);
        let (key, raw) = s
            .split_once('=')
            .ok_or_else(|| blame("must be key=value, e.g. operating.backlash_um=40".into()))?;
        if raw.contains(['\n', '\r']) {
            return Err(blame(
                "the value must be one line (a TOML number, string, array or inline table)".into(),
            ));
        }
        let value = parse_toml_scalar(raw.trim());
        let key = key.trim();
        let path: String = if key.contains('.') || TOP_LEVEL.contains(&key) || key.is_empty() {
            key.to_string()
        } else {
            bare(key, &value).map_err(blame)?.to_string()
        };
        if path.starts_with("pair.") {
            if let Some(file) = file {
                inline_pair(doc, file)?;
            }
        }
        set_dotted(doc, &path, value).map_err(|e| match e {
            Error::Input { rule, .. } => blame(rule),
            other => other,
        })?;
        let mut parts = path.split('.');
        if let (Some(table), Some(last), None) = (parts.next(), parts.next(), parts.next()) {
            let last = last.split('[').next().unwrap_or(last);
            for (t, group) in ONE_OF {
                if t == table && group.contains(&last) {
                    if let Some(tab) = doc.get_mut(t).and_then(|x| x.as_table_mut()) {
                        tab.retain(|k, _| k == last || !group.contains(&k));
                    }
                }
            }
        }
        paths.push(path);
    }
    Ok(paths)
}

/// Writes the pair file named by `doc.pair` (relative to `file`, the document's own file) inline, with its
/// `[material]` unless the document has one, so `pair.*` keys can be set. A document with an
/// inline `[pair]` (or none) is left as it is.
pub fn inline_pair(doc: &mut toml::Value, file: &Path) -> Result<()> {
    let Some(t) = doc.as_table_mut() else {
        return Ok(());
    };
    let Some(toml::Value::String(rel)) = t.get("pair").cloned() else {
        return Ok(());
    };
    let path = file.parent().unwrap_or(Path::new("")).join(&rel);
    let pf = read_toml_value(&path).map_err(|e| referenced(file, "pair", &rel, e))?;
    let pt = pf
        .as_table()
        .and_then(|x| x.get("pair"))
        .filter(|p| p.is_table())
        .ok_or_else(|| {
            Error::input(
                "pair",
                &rel,
                "the pair file must contain an inline [pair] table",
            )
        })?;
    t.insert("pair".into(), pt.clone());
    if !t.contains_key("material") {
        if let Some(m) = pf.as_table().and_then(|x| x.get("material")) {
            t.insert("material".into(), m.clone());
        }
    }
    Ok(())
}

/// An I/O error on a file that `field` = `rel` in `file` names: an input error that names
/// the referencing file, the field and the file that cannot be read (the OS error once).
pub fn referenced(file: &Path, field: &str, rel: impl std::fmt::Display, e: Error) -> Error {
    match e {
        Error::Io { path, source } => Error::input(
            field,
            format!("\"{rel}\" (in {})", file.display()),
            format!("cannot read {}: {source}", path.display()),
        ),
        other => other,
    }
}

/// Parses a command-line value as a TOML value (number, bool, array, inline table, string);
/// anything that is not exactly one TOML value is the string as written.
pub fn parse_toml_scalar(raw: &str) -> toml::Value {
    toml::from_str::<toml::Table>(&format!("v = {raw}"))
        .ok()
        .filter(|t| t.len() == 1)
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.to_string()))
}

/// Sets `doc[a][b]... = value` for the dotted key `a.b...`, creating tables as needed; a last
/// segment `name[i]` sets element `i` of an existing array.
pub fn set_dotted(doc: &mut toml::Value, key: &str, value: toml::Value) -> Result<()> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(Error::input(
            "--set",
            key,
            "key must be a dotted path such as operating.load_n_per_mm",
        ));
    }
    let mut cur = doc;
    for (n, p) in parts[..parts.len() - 1].iter().enumerate() {
        let t = cur.as_table_mut().ok_or_else(|| {
            Error::input(
                "--set",
                key,
                format!("`{}` is not a table", parts[..n].join(".")),
            )
        })?;
        cur = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(Default::default()));
    }
    let parent = parts[..parts.len() - 1].join(".");
    let t = cur
        .as_table_mut()
        .ok_or_else(|| Error::input("--set", key, format!("`{parent}` is a value, not a table")))?;
    let last = parts[parts.len() - 1];
    match last.split_once('[') {
        None => {
            t.insert(last.to_string(), value);
        }
        Some((name, idx)) => {
            let i = idx
                .strip_suffix(']')
                .and_then(|x| x.parse::<usize>().ok())
                .ok_or_else(|| {
                    Error::input(
                        "--set",
                        key,
                        "an element is written name[i], e.g. pair.profile_shift[1]",
                    )
                })?;
            let a = t
                .get_mut(name)
                .and_then(|a| a.as_array_mut())
                .ok_or_else(|| {
                    Error::input(
                        "--set",
                        key,
                        format!("`{name}` is not an array in the file: give the whole value, e.g. {parent}.{name}=[a, b]"),
                    )
                })?;
            let len = a.len();
            *a.get_mut(i).ok_or_else(|| {
                Error::input("--set", key, format!("`{name}` has {len} elements"))
            })? = value;
        }
    }
    Ok(())
}

impl CaseFile {
    /// Reads a case (or pair) file and applies `--set` overrides (dotted paths only).
    pub fn load(path: &Path, sets: &[String]) -> Result<Self> {
        Self::load_with(path, sets, &dotted_only)
    }

    /// Reads a case file and applies `--set` overrides ([`apply_overrides_in`]), bare names
    /// resolved by `bare`. A form error (unknown key, wrong type) that only the overrides
    /// cause is blamed on the first `--set` that causes it, not on the file.
    pub fn load_with(path: &Path, sets: &[String], bare: BareKeys) -> Result<Self> {
        Self::from_value_with(read_toml_value(path)?, path, sets, bare)
    }

    /// [`CaseFile::load_with`] for the file a command was given: a missing file is an input
    /// error naming `FILE` ([`read_command_file`]).
    pub fn load_command(path: &Path, sets: &[String], bare: BareKeys) -> Result<Self> {
        Self::from_value_with(read_command_file(path)?, path, sets, bare)
    }

    /// Reads the base case of a sweep file: the document without its `[sweep]` and `[output]`
    /// tables (the axes and what to draw), then `--set` overrides as [`CaseFile::load_with`]
    /// applies them. With one `--set` per swept key (its dotted path and the point's value)
    /// and the run's schedule (`integration.*`), this is the case a sweep integrated at that
    /// point, from the case's initial state (a continuation point starts elsewhere).
    pub fn load_sweep_base(path: &Path, sets: &[String], bare: BareKeys) -> Result<Self> {
        let mut doc0 = read_command_file(path)?;
        let Some(t) = doc0.as_table_mut() else {
            return Err(Error::Parse {
                path: path.into(),
                message: "not a TOML table".into(),
            });
        };
        if !t.get("sweep").is_some_and(|s| s.is_table()) {
            return Err(Error::input(
                "--sweep-base",
                path.display(),
                "not a sweep file (it has no [sweep] table): give a sweep file, or drop --sweep-base to simulate a case file",
            ));
        }
        t.remove("sweep");
        t.remove("output");
        Self::from_value_with(doc0, path, sets, bare)
    }

    /// Builds a case from the document `doc0` read from `path` with `--set` overrides applied;
    /// an error that only the overrides cause is blamed on the `--set` that causes it.
    pub fn from_value_with(
        doc0: toml::Value,
        path: &Path,
        sets: &[String],
        bare: BareKeys,
    ) -> Result<Self> {
        let mut doc = doc0.clone();
        apply_overrides_in(&mut doc, sets, Some(path), bare)?;
        blame_sets(
            &doc0,
            sets,
            |d, s| apply_overrides_in(d, s, Some(path), bare).map(|_| ()),
            |d| Self::from_value(d, path).map(|_| ()),
        )?;
        Self::from_value(doc, path)
    }

    /// Builds a case from an already-parsed TOML document that came from `path`.
    pub fn from_value(doc: toml::Value, path: &Path) -> Result<Self> {
        if doc.get("sweep").is_some_and(|s| s.is_table()) {
            return Err(Error::Parse {
                path: path.into(),
                message: format!(
                    "this is a sweep file (it has a [sweep] table): run it with `gearsweep sweep {} --out DIR`; `simulate` and `stiffness` take a case file (the tables without [sweep] and [output]); `simulate --sweep-base` runs the sweep file's base case",
                    path.display()
                ),
            });
        }
        let spec: CaseSpec = doc
            .clone()
            .try_into()
            .map_err(|e: toml::de::Error| Error::form(path, &doc, &e.to_string()))?;
        let base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Ok(Self {
            spec,
            base_dir,
            path: path.into(),
        })
    }

    /// The pair and material: inline, or loaded from the referenced pair file.
    pub fn pair_and_material(&self) -> Result<(PairSpec, MaterialSpec)> {
        match &self.spec.pair {
            None => Err(Error::input(
                "pair",
                "(missing)",
                "a [pair] table or pair = \"file.toml\" is required",
            )),
            Some(PairRef::Inline(p)) => {
                Ok((p.clone(), self.spec.material.clone().unwrap_or_default()))
            }
            Some(PairRef::Path(rel)) => {
                let path = self.base_dir.join(rel);
                let inner = CaseFile::load(&path, &[])
                    .map_err(|e| referenced(&self.path, "pair", rel.display(), e))?;
                match &inner.spec.pair {
                    Some(PairRef::Inline(p)) => Ok((
                        p.clone(),
                        self.spec
                            .material
                            .clone()
                            .or(inner.spec.material.clone())
                            .unwrap_or_default(),
                    )),
                    _ => Err(Error::input(
                        "pair",
                        rel.display(),
                        "the pair file must contain an inline [pair] table",
                    )),
                }
            }
        }
    }

    /// The `[modification]` table: this file's, else the referenced pair file's, else none.
    pub fn modification_spec(&self) -> Result<Option<crate::stiffness::ModificationSpec>> {
        if self.spec.modification.is_some() {
            return Ok(self.spec.modification.clone());
        }
        match &self.spec.pair {
            Some(PairRef::Path(rel)) => Ok(CaseFile::load(&self.base_dir.join(rel), &[])?
                .spec
                .modification),
            _ => Ok(None),
        }
    }

    /// Resolves a path given in this file relative to the file's directory.
    pub fn resolve_path(&self, rel: &Path) -> PathBuf {
        self.base_dir.join(rel)
    }
}
