//! The parameter registry: every preset key declared once, in [`PARAMS`].
//!
//! A row names the key (dotted for a key of a table: `lighting.ambient`), its
//! type with its default, allowed range and accessors on [`RenderParams`], a
//! one-line doc, and how the rest of volwb treats it: whether presets write it
//! always or only when it differs from its default, where and how the
//! workbench shows it, whether it selects a pipeline variant, whether compare
//! views may override it and whether `volwb converge` may sweep it.
//!
//! What is derived from the table: the preset keys and their order, reading
//! and writing them (`preset.rs`: its messages come from the row's range),
//! `--set`, the workbench's controls (`src/app/controls/mod.rs`), compare
//! overrides (`src/app/compare/`), the sweep axes (`bench/converge.rs`), where
//! bench varies a key (`bench/cases.rs`), and the shader's view of it: the
//! uniform members and pipeline constants generated into the WGSL, and the
//! words written for them (`render/gpu_data.rs`, `render/raymarch.rs`).
//! Rows of kind [`Kind::Custom`] (the version, vectors, strings, the optional
//! iso value and the tables) are read, written and shown by hand; their row
//! fixes only their place among the keys.
//!
//! This module knows nothing of TOML or egui (the fuzz targets build it).

use crate::params::limits::{self, DENSITY_MAX, GAMMA_MAX, LIGHTING_MAX, SHADOW_MIP_MAX};
use crate::params::{Classification, Lod, Mode, RenderParams, Skipping, Stage};
use crate::volume::macrocells::CELL_SIZES;

mod rows;

pub use rows::PARAMS;

/// One preset key.
#[derive(Clone, Copy, Debug)]
pub struct Param {
    /// The preset key, dotted for a key of a table (`lighting.ambient`).
    pub key: &'static str,
    /// The workbench's label ("Steps N").
    pub label: &'static str,
    /// One line: what the key does (the control's hover text).
    pub doc: &'static str,
    /// Type, default, range and accessors.
    pub kind: Kind,
    /// When a preset file contains the key.
    pub write: Write,
    /// The side-panel section that shows the key's control.
    pub section: Section,
    /// How the control looks.
    pub control: Control,
    /// A unit shown after the value in menus ("voxels").
    pub unit: &'static str,
    /// How the raymarch shader sees the key: a member of its uniforms, a
    /// pipeline constant of its own, or through values `src/render/` derives.
    pub shader: Shader,
    /// Compare views may override the key; the text is its tag in a view's
    /// caption (`C` gives "C 16"; empty: the value's name alone).
    pub compare: Option<&'static str>,
    /// `volwb converge --param KEY` (and the workbench's convergence window) may sweep it.
    pub sweep: Option<SweepAxis>,
    /// The boolean key that enables the control (the jitter seed needs jitter on).
    pub enabled_by: Option<&'static str>,
    /// Whether the key can change what `params` render, besides
    /// `enabled_by` (the shadow steps only at stage 5): `volwb bench` varies a
    /// key only in the cases where it is used.
    pub used: fn(&RenderParams) -> bool,
    /// The boolean key that setting this key by hand turns off
    /// (moving the shadow mip turns `shadow_mip_auto` off).
    pub turns_off: Option<&'static str>,
}

/// How the raymarch shader (`shaders/raymarch/`) sees a key. The WGSL for
/// [`Shader::Uniform`] and [`Shader::Switch`] is generated from the table
/// (`src/render/gpu_data.rs`), so such a key reaches the shader by its row alone.
#[derive(Clone, Copy, Debug)]
pub enum Shader {
    /// Not as itself: unused there, or through a value `src/render/gpu_data.rs`
    /// derives from it (the gamma as `inv_gamma`, the clamped shadow mip).
    Derived,
    /// A member of the shader's `Uniforms`, `u.NAME` with the key's name
    /// inside its table (`u.ambient` for `lighting.ambient`): `f32` for a
    /// float, `u32` for an integer, a boolean (0 or 1) or a choice's index.
    Uniform,
    /// A boolean pipeline constant, `override NAME: bool`, the key's name in
    /// capitals (`SHADING`): each value compiles its own pipeline, on when the
    /// key is on and `applies(params, scalar)` (the stages and modes that read it).
    Switch { applies: fn(&RenderParams, bool) -> bool },
    /// Selects pipeline constants that `src/render/raymarch/pipeline.rs` (`VariantKey`)
    /// derives by hand (the stage, the mode, the skipping).
    Variant,
}

/// A key's type, with its default, its allowed values and its field.
#[derive(Clone, Copy, Debug)]
pub enum Kind {
    /// An integer in `min..=max`, and when `one_of` is not empty one of those.
    Int {
        default: u32,
        min: u32,
        max: u32,
        one_of: &'static [u32],
        get: fn(&RenderParams) -> u32,
        set: fn(&mut RenderParams, u32),
    },
    /// A finite number (integers accepted) in `valid`.
    Float {
        default: f32,
        valid: FloatRange,
        get: fn(&RenderParams) -> f32,
        set: fn(&mut RenderParams, f32),
    },
    Bool {
        default: bool,
        get: fn(&RenderParams) -> bool,
        set: fn(&mut RenderParams, bool),
    },
    /// One of `names` (a string); values are indices into it.
    Choice {
        default: usize,
        names: &'static [&'static str],
        get: fn(&RenderParams) -> usize,
        set: fn(&mut RenderParams, usize),
    },
    /// Read, written and shown by hand; `string`: its value is a string
    /// (`--set` then takes the raw text).
    Custom {
        string: bool,
    },
}

/// The allowed numbers of a [`Kind::Float`] key.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FloatRange {
    pub min: f32,
    /// `min` itself is not allowed.
    pub min_open: bool,
    pub max: f32,
    /// Also reject values whose reciprocal overflows (a subnormal gamma).
    pub finite_reciprocal: bool,
    /// The range as error messages state it ("> 0 and <= 100").
    pub allowed: &'static str,
}

impl FloatRange {
    /// `min <= x <= max`.
    pub const fn closed(min: f32, max: f32, allowed: &'static str) -> Self {
        Self { min, min_open: false, max, finite_reciprocal: false, allowed }
    }

    /// `min < x <= max`.
    pub const fn above(min: f32, max: f32, allowed: &'static str) -> Self {
        Self { min, min_open: true, max, finite_reciprocal: false, allowed }
    }

    pub const fn with_finite_reciprocal(self) -> Self {
        Self { finite_reciprocal: true, ..self }
    }

    pub fn contains(&self, x: f32) -> bool {
        let above_min = if self.min_open { x > self.min } else { x >= self.min };
        above_min && x <= self.max && (!self.finite_reciprocal || (1.0 / x).is_finite())
    }
}

/// When presets write a key.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Write {
    /// Every preset (the SPEC §4 keys).
    Always,
    /// Only when it differs from its default (bit for bit), so SPEC-only
    /// presets stay SPEC-only. A table's keys are written all together, when
    /// any of them differs.
    UnlessDefault,
}

/// Where the workbench shows a key's control.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Section {
    /// Not by the generic controls (custom keys, or drawn with another key).
    None,
    Stage,
    Raymarch,
    Surface,
    Acceleration,
}

/// How a key's control looks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Control {
    /// Drawn by its section's own code.
    Custom,
    /// A log-scale rail and number box for expensive settings, from the
    /// range's minimum to `max` (`None`: the range's maximum); `smallest` is
    /// the rail's lowest positive value.
    Log { smallest: f64, max: Option<f64> },
    /// A slider over `min..=max` (values outside stay allowed in presets).
    Slider { min: f64, max: f64, log: bool },
    /// A number box over the whole range.
    Drag,
    /// A checkbox (booleans).
    Check,
    /// A drop-down menu (choices, integers with `one_of`).
    Menu,
    /// A mip level of the volume: limited to its levels, showing the level used.
    MipLevel,
}

/// How `volwb converge` sweeps an integer key.
#[derive(Clone, Copy, Debug)]
pub struct SweepAxis {
    /// The values are mip levels: the default sweep is every level of the
    /// volume, the finest (smallest) is the most accurate, and levels past
    /// the last are clamped to it. Otherwise the default sweep is the powers
    /// of two in `powers_of_two` and the largest value is the most accurate.
    pub levels: bool,
    pub powers_of_two: (u32, u32),
    /// The stages whose image the key changes.
    pub stages: &'static [Stage],
}

/// A value of a non-custom key, as compare overrides hold it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    Int(u32),
    Float(f32),
    Bool(bool),
    /// An index into the key's names.
    Choice(usize),
}

impl Value {
    /// Equal bit for bit (`-0.0` differs from `0.0`).
    pub fn same(self, other: Value) -> bool {
        match (self, other) {
            (Value::Float(a), Value::Float(b)) => a.to_bits() == b.to_bits(),
            (a, b) => a == b,
        }
    }
}

impl Param {
    /// The defaults every row starts from (`..Param::BASE`): a custom key,
    /// written always, shown by hand, not a switch, not overridable.
    pub const BASE: Param = Param {
        key: "",
        label: "",
        doc: "",
        kind: Kind::Custom { string: false },
        write: Write::Always,
        section: Section::None,
        control: Control::Custom,
        unit: "",
        shader: Shader::Derived,
        compare: None,
        sweep: None,
        enabled_by: None,
        used: |_| true,
        turns_off: None,
    };

    /// The table the key belongs to (`lighting` of `lighting.ambient`).
    pub fn table(&self) -> Option<&'static str> {
        self.key.split_once('.').map(|(t, _)| t)
    }

    /// The key inside its table (`ambient` of `lighting.ambient`).
    pub fn name(&self) -> &'static str {
        self.key.split_once('.').map_or(self.key, |(_, k)| k)
    }

    /// Each value compiles its own raymarch pipeline (WGSL pipeline constants):
    /// changing it may compile a variant on first use.
    pub fn pipeline_switch(&self) -> bool {
        matches!(self.shader, Shader::Switch { .. } | Shader::Variant)
    }

    /// The key's name in the shader: `ambient` of `lighting.ambient` as a
    /// uniform member, `SHADING` of `shading` as a pipeline constant.
    pub fn shader_name(&self) -> String {
        match self.shader {
            Shader::Switch { .. } => self.name().to_ascii_uppercase(),
            _ => self.name().to_owned(),
        }
    }

    /// Whether the key can change what `p` renders: [`Param::used`], and its
    /// `enabled_by` key is on.
    pub fn is_used(&self, p: &RenderParams) -> bool {
        (self.used)(p) && self.enabled_by.and_then(param).is_none_or(|on| on.get(p) == Some(Value::Bool(true)))
    }

    /// Whether the table drives the key (it is not [`Kind::Custom`]).
    pub fn is_generic(&self) -> bool {
        !matches!(self.kind, Kind::Custom { .. })
    }

    /// Whether the key's value is a string (choices and custom string keys).
    pub fn takes_string(&self) -> bool {
        matches!(self.kind, Kind::Choice { .. } | Kind::Custom { string: true })
    }

    /// The key's value in `p`; `None` for a custom key.
    pub fn get(&self, p: &RenderParams) -> Option<Value> {
        Some(match self.kind {
            Kind::Int { get, .. } => Value::Int(get(p)),
            Kind::Float { get, .. } => Value::Float(get(p)),
            Kind::Bool { get, .. } => Value::Bool(get(p)),
            Kind::Choice { get, .. } => Value::Choice(get(p)),
            Kind::Custom { .. } => return None,
        })
    }

    /// Sets the key in `p` (a value of another kind, or a choice index out of
    /// range, is ignored: callers pass values of this key).
    pub fn set(&self, p: &mut RenderParams, v: Value) {
        match (self.kind, v) {
            (Kind::Int { set, .. }, Value::Int(x)) => set(p, x),
            (Kind::Float { set, .. }, Value::Float(x)) => set(p, x),
            (Kind::Bool { set, .. }, Value::Bool(x)) => set(p, x),
            (Kind::Choice { set, names, .. }, Value::Choice(i)) if i < names.len() => set(p, i),
            _ => {}
        }
    }

    /// Sets the key as a user does: also turns off [`Param::turns_off`].
    pub fn set_by_hand(&self, p: &mut RenderParams, v: Value) {
        self.set(p, v);
        if let Some(switch) = self.turns_off.and_then(param) {
            switch.set(p, Value::Bool(false));
        }
    }

    /// The key's default; `None` for a custom key.
    pub fn default_value(&self) -> Option<Value> {
        Some(match self.kind {
            Kind::Int { default, .. } => Value::Int(default),
            Kind::Float { default, .. } => Value::Float(default),
            Kind::Bool { default, .. } => Value::Bool(default),
            Kind::Choice { default, .. } => Value::Choice(default),
            Kind::Custom { .. } => return None,
        })
    }

    /// Whether `p` holds the default, bit for bit (custom keys: true).
    pub fn is_default(&self, p: &RenderParams) -> bool {
        match (self.get(p), self.default_value()) {
            (Some(v), Some(d)) => v.same(d),
            _ => true,
        }
    }

    /// A value as a view's caption shows it ("C 16", "fast", "shaded").
    pub fn caption(&self, v: Value) -> String {
        let tag = self.compare.unwrap_or(self.key);
        match (v, self.kind) {
            (Value::Choice(i), Kind::Choice { names, .. }) => names.get(i).copied().unwrap_or("?").to_owned(),
            (Value::Bool(true), _) => tag.to_owned(),
            (Value::Bool(false), _) => format!("not {tag}"),
            (Value::Int(n), _) => format!("{tag} {n}"),
            (Value::Float(x), _) => format!("{tag} {x}"),
            (Value::Choice(i), _) => format!("{tag} {i}"),
        }
    }
}

/// The row of `key` (dotted for a table's key).
pub fn param(key: &str) -> Option<&'static Param> {
    PARAMS.iter().find(|p| p.key == key)
}

/// The row of `key`, at compile time (panics, so fails to build, if there is none).
pub const fn row(key: &str) -> &'static Param {
    let mut i = 0;
    while i < PARAMS.len() {
        if str_eq(PARAMS[i].key, key) {
            return &PARAMS[i];
        }
        i += 1;
    }
    panic!("no such parameter");
}

/// The keys of table `table` inside it (`ambient` of `lighting.ambient`), in
/// order, at compile time; `N` must be their count (else the build fails).
pub const fn table_keys<const N: usize>(table: &str) -> [&'static str; N] {
    let mut out = [""; N];
    let (mut n, mut i) = (0, 0);
    let t = table.as_bytes();
    while i < PARAMS.len() {
        let key = PARAMS[i].key.as_bytes();
        if key.len() > t.len() + 1 && key[t.len()] == b'.' {
            let (head, rest) = key.split_at(t.len());
            if bytes_eq(head, t) {
                assert!(n < N, "the table has more keys than N");
                let (_, name) = rest.split_at(1);
                out[n] = match std::str::from_utf8(name) {
                    Ok(name) => name,
                    Err(_) => panic!("a key is not UTF-8"),
                };
                n += 1;
            }
        }
        i += 1;
    }
    assert!(n == N, "the table has fewer keys than N");
    out
}

const fn str_eq(a: &str, b: &str) -> bool {
    bytes_eq(a.as_bytes(), b.as_bytes())
}

const fn bytes_eq(a: &[u8], b: &[u8]) -> bool {
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

/// Top-level keys, in the order presets are written.
pub fn top_level_keys() -> Vec<&'static str> {
    PARAMS.iter().filter(|p| p.table().is_none()).map(|p| p.key).collect()
}

/// The rows of table `table` (`lighting`), in order.
pub fn table_rows(table: &str) -> impl Iterator<Item = &'static Param> + '_ {
    PARAMS.iter().filter(move |p| p.table() == Some(table))
}

/// The rows the generic controls of `section` show, in order.
pub fn section_rows(section: Section) -> impl Iterator<Item = &'static Param> {
    PARAMS.iter().filter(move |p| p.section == section && p.is_generic())
}

/// The rows compare views may override, in order.
pub fn compare_rows() -> impl Iterator<Item = &'static Param> {
    PARAMS.iter().filter(|p| p.compare.is_some() && p.is_generic())
}

/// The rows the shader reads as uniforms ([`Shader::Uniform`]), in order.
pub fn uniform_rows() -> impl Iterator<Item = &'static Param> {
    PARAMS.iter().filter(|p| matches!(p.shader, Shader::Uniform))
}

/// How many rows are [`Shader::Uniform`], at compile time.
pub const fn uniform_count() -> usize {
    let (mut n, mut i) = (0, 0);
    while i < PARAMS.len() {
        if matches!(PARAMS[i].shader, Shader::Uniform) {
            n += 1;
        }
        i += 1;
    }
    n
}

/// The rows that are pipeline constants of their own ([`Shader::Switch`]), in order.
pub fn switch_rows() -> impl Iterator<Item = &'static Param> {
    PARAMS.iter().filter(|p| matches!(p.shader, Shader::Switch { .. }))
}

/// The rows `volwb converge` may sweep, in order.
pub fn sweep_rows() -> impl Iterator<Item = &'static Param> {
    PARAMS.iter().filter(|p| p.sweep.is_some())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_default_is_the_models_default() {
        let d = RenderParams::default();
        for row in PARAMS.iter().filter(|r| r.is_generic()) {
            assert!(row.is_default(&d), "{}: the row's default differs from RenderParams::default()", row.key);
        }
    }

    #[test]
    fn keys_are_unique_and_tables_follow_their_row() {
        for (i, row) in PARAMS.iter().enumerate() {
            assert!(PARAMS[..i].iter().all(|r| r.key != row.key), "{} twice", row.key);
            if let Some(table) = row.table() {
                let at = PARAMS.iter().position(|r| r.key == table).unwrap_or_else(|| panic!("no row for table {table}"));
                assert!(at < i && PARAMS[at + 1..i].iter().all(|r| r.table() == Some(table)), "{} is not under its table", row.key);
            }
            assert_eq!(param(row.key).map(|r| r.key), Some(row.key));
        }
        assert_eq!(row("steps").key, "steps");
    }

    #[test]
    fn accessors_touch_only_their_field() {
        for row in PARAMS.iter().filter(|r| r.is_generic()) {
            let base = RenderParams::default();
            let mut changed = base.clone();
            let other = match row.kind {
                Kind::Int { min, max, one_of, default, .. } => {
                    Value::Int(one_of.iter().copied().find(|&v| v != default).unwrap_or(if default == max { min } else { max }))
                }
                Kind::Float { valid, .. } => Value::Float(valid.max),
                Kind::Bool { default, .. } => Value::Bool(!default),
                Kind::Choice { default, names, .. } => Value::Choice((default + 1) % names.len()),
                Kind::Custom { .. } => unreachable!(),
            };
            row.set(&mut changed, other);
            assert!(row.get(&changed).unwrap().same(other), "{}", row.key);
            for r in PARAMS.iter().filter(|r| r.is_generic() && r.key != row.key) {
                assert!(r.get(&changed).unwrap().same(r.get(&base).unwrap()), "setting {} changed {}", row.key, r.key);
            }
            row.set(&mut changed, row.default_value().unwrap());
            assert_eq!(changed, base, "{}", row.key);
        }
    }

    #[test]
    fn choices_name_their_enum_in_order() {
        assert!(Stage::ALL.iter().enumerate().all(|(i, s)| *s as usize == i && Stage::from_name(Stage::NAMES[i]) == Some(*s)));
        assert!(Mode::ALL.iter().enumerate().all(|(i, m)| *m as usize == i && Mode::from_name(Mode::NAMES[i]) == Some(*m)));
        assert!(Skipping::ALL.iter().enumerate().all(|(i, s)| *s as usize == i && Skipping::from_name(Skipping::NAMES[i]) == Some(*s)));
    }

    #[test]
    fn enabling_and_switched_off_keys_are_booleans() {
        for row in PARAMS {
            for key in [row.enabled_by, row.turns_off].into_iter().flatten() {
                assert!(matches!(param(key).map(|r| r.kind), Some(Kind::Bool { .. })), "{}: {key}", row.key);
            }
        }
        let mut p = RenderParams { shadow_mip_auto: true, ..RenderParams::default() };
        row("shadow_mip").set_by_hand(&mut p, Value::Int(2));
        assert_eq!((p.shadow_mip, p.shadow_mip_auto), (2, false));
    }

    #[test]
    fn shader_keys_have_a_kind_the_shader_can_hold() {
        // A uniform is one 32-bit word of a table-driven value; a switch a boolean.
        for row in uniform_rows() {
            assert!(row.is_generic(), "{}: a uniform key must not be custom", row.key);
        }
        for row in switch_rows() {
            assert!(matches!(row.kind, Kind::Bool { .. }), "{}: a switch must be a boolean", row.key);
            assert!(row.pipeline_switch());
        }
        let names: Vec<String> = PARAMS.iter().filter(|r| !matches!(r.shader, Shader::Derived)).map(|r| r.shader_name()).collect();
        for (i, name) in names.iter().enumerate() {
            assert!(!names[..i].contains(name), "two keys are `{name}` in the shader");
        }
        assert_eq!(uniform_count(), uniform_rows().count());
        assert_eq!(row("lighting.ambient").shader_name(), "ambient");
        assert_eq!(row("early_termination").shader_name(), "EARLY_TERMINATION");
    }

    #[test]
    fn acceleration_keys_have_controls() {
        let keys: Vec<_> = section_rows(Section::Acceleration).map(|r| r.key).collect();
        for k in ["jitter", "jitter_seed", "early_termination", "termination_threshold", "skipping", "macrocell_size", "light_volume_size"]
        {
            assert!(keys.contains(&k), "{k}");
        }
    }
}
