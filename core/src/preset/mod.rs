//! Presets: the TOML files of SPEC §4 and the CLI's `--set key=value` (SPEC §5).
//!
//! A preset is parsed into a [`toml::Table`] and then walked by hand (not with a
//! serde derive), so that every error names the file, the key (dotted for the
//! camera table: `camera.distance`) and the allowed range or values, on one line.
//! [`apply_set`] goes through the very same validation as [`from_toml_str`], so a
//! value is accepted on the command line exactly when it is accepted in a file,
//! and an error leaves the parameters unchanged (nothing is half-applied).
//!
//! The keys, their order and, for the scalar keys, their types, defaults and
//! ranges come from the parameter registry ([`crate::registry::PARAMS`]): a
//! scalar key is read, written and `--set` by the generic code here from its
//! row; the version, vectors, strings, `iso_value` and the `[transfer]` and
//! `[camera]` tables are read and written by hand.
//!
//! Rules (SPEC §4 plus the project's decisions, marked *project*):
//!
//! | key                | type                     | allowed                                   |
//! |--------------------|--------------------------|-------------------------------------------|
//! | `version`          | integer                  | `1`; *project:* a missing version is read as 1 |
//! | `stage`            | string                   | `box`, `texture`, `average`, `composite`, `shadows` (names only, no numbers) |
//! | `mode`             | string                   | `naive`, `faithful`, `fast`               |
//! | `density`          | number                   | `0 <= C <= 1e6` (*project* upper bound: keeps `C * A * s` finite in f32, so the shadow sum cannot turn into inf * 0 = NaN) |
//! | `steps`            | integer                  | `1..=4096`                                |
//! | `shadow_steps`     | integer                  | `1..=1024`                                |
//! | `shadow_mip`       | integer                  | `0..=15` (*project* bound: 16 levels is a 32768^3 volume; clamping to the volume's last level happens where it is used) |
//! | `light_dir`        | array of 3 numbers       | finite, not all zero as f32 (normalized in f64 where it is used) |
//! | `gamma`            | number                   | `0 < gamma <= 100` (*project* upper bound; a subnormal gamma, whose reciprocal overflows, is rejected too) |
//! | `background`       | array of 3 numbers       | each in `[0, 1]`                          |
//! | `volume`           | string                   | non-empty (*project*)                     |
//! | `description`      | string                   | one line: no `\n` or `\r` (*project*)     |
//! | `shadow_mip_auto`  | boolean                  | *project* key, default false: M is the level four above the coarsest (16^3 of 256^3) instead of `shadow_mip` |
//! | `camera.yaw_deg`   | number                   | any finite                                |
//! | `camera.pitch_deg` | number                   | any finite (clamped to [-89, 89] where used, SPEC §2) |
//! | `camera.distance`  | number                   | `> 0`                                     |
//! | `camera.fov_y_deg` | number                   | `(0, 180)` exclusive                      |
//! | `camera.target`    | array of 3 numbers       | finite                                    |
//!
//! - Missing keys take [`RenderParams::default()`] values; a key not in the table
//!   is an error (the project defines no extra keys yet).
//! - Integers are accepted for float keys, floats are not accepted for integer
//!   keys (`steps = 64.0` is an error). NaN and infinities (`nan`, `inf`) are
//!   errors, and so is a number that only overflows when narrowed to f32 (`1e39`).
//! - [`to_toml_string`] writes every key, in SPEC §4 order (`mode` after
//!   `background`, `volume` and `description`, which are written only when set),
//!   the `[camera]` table last. An f32 is written as its shortest decimal that
//!   reads back to the same f32 (`0.70710677`), always as a TOML float (`16.0`,
//!   `-0.0`; exponent form such as `1e-7` below 1e-4 and from 1e16 up), so
//!   `from_toml_str(&to_toml_string(p), None) == Ok(p)` bit for bit.
//! - [`save`] writes a temporary file in the target's directory and renames it
//!   over the target, so a failure never leaves a half-written preset.
//! - `--set` ([`apply_set`]): `key=value`, key dotted (`camera.yaw_deg=30`). The
//!   value is read as a TOML value; if that fails it is taken as a bare string
//!   (`stage=shadows`, `volume=builtin:house256`). *Project:* for the string keys
//!   (`stage`, `mode`, `volume`, `description`) the raw text is used whenever it
//!   does not parse as a TOML string, so `description=2 lights` or `volume=64`
//!   are strings. `camera={...}` replaces the whole camera table (missing camera
//!   keys then take their defaults).

mod cut;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::LazyLock;

use glam::Vec3;
use toml::{Table, Value};

use crate::params::{Camera, RenderParams, Transfer};
use crate::registry::{self, Kind, PARAMS, Param, Write};
use crate::text::one_line;

pub use crate::params::limits::{DENSITY_MAX, GAMMA_MAX, LIGHTING_MAX, SHADOW_MIP_MAX};

/// The only preset format version.
pub const VERSION: i64 = 1;

/// Top-level keys, in SPEC §4 order (the order [`to_toml_string`] writes):
/// the registry's ([`crate::registry::PARAMS`]).
pub static KEYS: LazyLock<Vec<&'static str>> = LazyLock::new(registry::top_level_keys);
/// Keys of the `[camera]` table, in SPEC §4 order.
pub const CAMERA_KEYS: [&str; 5] = ["yaw_deg", "pitch_deg", "distance", "fov_y_deg", "target"];
/// Keys of the `[transfer]` table (SPEC §6).
pub const TRANSFER_KEYS: [&str; 4] = ["range", "opacity", "color", "gradient_opacity"];
/// Keys of the `[lighting]` table (SPEC §7): the registry's `lighting.*` rows
/// (the build fails unless the count is theirs).
pub const LIGHTING_KEYS: [&str; 4] = registry::table_keys("lighting");

/// Everything that can go wrong with a preset or a `--set`. Every message is one
/// line naming the file (when there is one), the key and what is allowed.
#[derive(thiserror::Error, Debug)]
pub enum PresetError {
    #[error("{}: cannot {action} preset: {source}", path.display())]
    Io {
        path: PathBuf,
        /// "read" or "write".
        action: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error("{}invalid TOML{}: {message}", loc(path), position(*line, *column))]
    Parse {
        path: Option<PathBuf>,
        /// 1-based line and column (in characters) of the error, when known.
        line: Option<usize>,
        column: Option<usize>,
        message: String,
    },
    #[error("{}unknown key {key} (allowed: {allowed})", loc(path))]
    UnknownKey { path: Option<PathBuf>, key: String, allowed: String },
    #[error("{}{key} has the wrong type: expected {expected}, found {found}", loc(path))]
    WrongType { path: Option<PathBuf>, key: String, expected: String, found: String },
    #[error("{}{key} = {value} is out of range: allowed {allowed}", loc(path))]
    OutOfRange { path: Option<PathBuf>, key: String, value: String, allowed: String },
    #[error("{}{key} = {value} is not a finite number: NaN and infinities are not allowed (nor values beyond the f32 range)", loc(path))]
    NotFinite { path: Option<PathBuf>, key: String, value: String },
    #[error("{}version = {found} is not supported: allowed 1", loc(path))]
    BadVersion { path: Option<PathBuf>, found: String },
    #[error("--set {assignment}: {reason}")]
    BadAssignment { assignment: String, reason: String },
}

impl PresetError {
    /// The file the error is about, if any.
    pub fn path(&self) -> Option<&Path> {
        match self {
            PresetError::Io { path, .. } => Some(path),
            PresetError::Parse { path, .. }
            | PresetError::UnknownKey { path, .. }
            | PresetError::WrongType { path, .. }
            | PresetError::OutOfRange { path, .. }
            | PresetError::NotFinite { path, .. }
            | PresetError::BadVersion { path, .. } => path.as_deref(),
            PresetError::BadAssignment { .. } => None,
        }
    }

    /// The (dotted) key the error is about, if any.
    pub fn key(&self) -> Option<&str> {
        match self {
            PresetError::UnknownKey { key, .. }
            | PresetError::WrongType { key, .. }
            | PresetError::OutOfRange { key, .. }
            | PresetError::NotFinite { key, .. } => Some(key),
            PresetError::BadVersion { .. } => Some("version"),
            _ => None,
        }
    }
}

fn loc(path: &Option<PathBuf>) -> String {
    match path {
        Some(p) => format!("{}: ", p.display()),
        None => String::new(),
    }
}

fn position(line: Option<usize>, column: Option<usize>) -> String {
    match (line, column) {
        (Some(l), Some(c)) => format!(" at line {l}, column {c}"),
        (Some(l), None) => format!(" at line {l}"),
        _ => String::new(),
    }
}

// ---------------------------------------------------------------------------
// Reading.

/// Parses preset text. `path` is only used in error messages.
pub fn from_toml_str(text: &str, path: Option<&Path>) -> Result<RenderParams, PresetError> {
    let table: Table = text.parse().map_err(|e: toml::de::Error| {
        let (line, column) = match e.span() {
            Some(span) => {
                let (l, c) = line_column(text, span.start);
                (Some(l), Some(c))
            }
            None => (None, None),
        };
        let message = e.message().trim().lines().map(str::trim).collect::<Vec<_>>().join("; ");
        PresetError::Parse { path: path.map(Path::to_path_buf), line, column, message: one_line(&message) }
    })?;
    from_table(&table, path)
}

/// Reads and parses a preset file.
pub fn load(path: &Path) -> Result<RenderParams, PresetError> {
    let text = std::fs::read_to_string(path).map_err(|source| PresetError::Io { path: path.to_path_buf(), action: "read", source })?;
    from_toml_str(&text, Some(path))
}

/// 1-based line and column (in characters) of a byte offset.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = before[line_start..].chars().count() + 1;
    (line, column)
}

/// Validation context: the file and the table prefix ("" or "camera.").
struct Ctx<'a> {
    path: Option<&'a Path>,
    prefix: &'static str,
}

impl Ctx<'_> {
    fn path(&self) -> Option<PathBuf> {
        self.path.map(Path::to_path_buf)
    }

    fn key(&self, key: &str) -> String {
        format!("{}{}", self.prefix, one_line(key))
    }

    fn wrong_type(&self, key: &str, expected: &str, found: &Value) -> PresetError {
        PresetError::WrongType { path: self.path(), key: self.key(key), expected: expected.to_string(), found: describe(found) }
    }

    fn out_of_range(&self, key: &str, value: &Value, allowed: impl Into<String>) -> PresetError {
        PresetError::OutOfRange { path: self.path(), key: self.key(key), value: show(value), allowed: allowed.into() }
    }

    fn not_finite(&self, key: &str, value: &Value) -> PresetError {
        PresetError::NotFinite { path: self.path(), key: self.key(key), value: show(value) }
    }

    fn check_keys(&self, table: &Table, known: &[&str]) -> Result<(), PresetError> {
        match table.keys().find(|k| !known.contains(&k.as_str())) {
            Some(k) => Err(PresetError::UnknownKey {
                path: self.path(),
                key: self.key(k),
                allowed: known.iter().map(|k| format!("{}{k}", self.prefix)).collect::<Vec<_>>().join(", "),
            }),
            None => Ok(()),
        }
    }

    /// A number (integer or float) as a finite f32.
    fn number(&self, key: &str, v: &Value, expected: &str) -> Result<f32, PresetError> {
        match v {
            Value::Integer(i) => Ok(*i as f32),
            Value::Float(f) => {
                let x = *f as f32;
                if x.is_finite() { Ok(x) } else { Err(self.not_finite(key, v)) }
            }
            other => Err(self.wrong_type(key, expected, other)),
        }
    }

    fn f32_key(&self, t: &Table, key: &str, default: f32, allowed: &str, ok: impl Fn(f32) -> bool) -> Result<f32, PresetError> {
        let Some(v) = t.get(key) else { return Ok(default) };
        let x = self.number(key, v, &format!("a number ({allowed})"))?;
        if ok(x) { Ok(x) } else { Err(self.out_of_range(key, v, format!("{allowed}{}", rounding_note(v)))) }
    }

    fn u32_key(&self, t: &Table, key: &str, default: u32, range: std::ops::RangeInclusive<u32>) -> Result<u32, PresetError> {
        let Some(v) = t.get(key) else { return Ok(default) };
        let allowed = format!("{}..={}", range.start(), range.end());
        match v {
            Value::Integer(i) => match u32::try_from(*i) {
                Ok(n) if range.contains(&n) => Ok(n),
                _ => Err(self.out_of_range(key, v, allowed)),
            },
            other => Err(self.wrong_type(key, &format!("an integer in {allowed}"), other)),
        }
    }

    fn vec3_key(&self, t: &Table, key: &str, default: Vec3, allowed: &str, ok: impl Fn(Vec3) -> bool) -> Result<Vec3, PresetError> {
        let Some(v) = t.get(key) else { return Ok(default) };
        let expected = format!("an array of 3 numbers ({allowed})");
        let Value::Array(items) = v else { return Err(self.wrong_type(key, &expected, v)) };
        if items.len() != 3 {
            return Err(self.wrong_type(key, &expected, v));
        }
        let mut c = [0.0f32; 3];
        for (slot, item) in c.iter_mut().zip(items) {
            *slot = match item {
                Value::Integer(_) | Value::Float(_) => self.number(key, item, &expected).map_err(|e| match e {
                    PresetError::NotFinite { .. } => self.not_finite(key, v),
                    e => e,
                })?,
                _ => return Err(self.wrong_type(key, &expected, v)),
            };
        }
        let x = Vec3::from_array(c);
        if ok(x) { Ok(x) } else { Err(self.out_of_range(key, v, format!("{allowed}{}", rounding_note(v)))) }
    }

    /// An array of exactly K finite numbers.
    fn numbers<const K: usize>(&self, key: &str, v: &Value, expected: &str) -> Result<[f32; K], PresetError> {
        let Value::Array(items) = v else { return Err(self.wrong_type(key, expected, v)) };
        if items.len() != K {
            return Err(self.wrong_type(key, expected, v));
        }
        let mut out = [0.0f32; K];
        for (slot, item) in out.iter_mut().zip(items) {
            *slot = match item {
                Value::Integer(_) | Value::Float(_) => self.number(key, item, expected).map_err(|e| match e {
                    PresetError::NotFinite { .. } => self.not_finite(key, v),
                    e => e,
                })?,
                _ => return Err(self.wrong_type(key, expected, v)),
            };
        }
        Ok(out)
    }

    /// A TF point list (SPEC §6): 1..=256 arrays of K numbers in [0, 1], x strictly increasing.
    fn points<const K: usize>(&self, t: &Table, key: &str, default: &[[f32; K]], shape: &str) -> Result<Vec<[f32; K]>, PresetError> {
        let Some(v) = t.get(key) else { return Ok(default.to_vec()) };
        let expected = format!("an array of 1 to {} points {shape}, each number in [0, 1]", Transfer::MAX_POINTS);
        let Value::Array(items) = v else { return Err(self.wrong_type(key, &expected, v)) };
        if items.is_empty() || items.len() > Transfer::MAX_POINTS {
            return Err(self.out_of_range(key, v, format!("1 to {} points", Transfer::MAX_POINTS)));
        }
        let mut points = Vec::with_capacity(items.len());
        for (i, item) in items.iter().enumerate() {
            let point_key = format!("{key}[{i}]");
            let p = self.numbers::<K>(&point_key, item, &format!("a point {shape} of {K} numbers"))?;
            if p.iter().any(|c| !(0.0..=1.0).contains(c)) {
                return Err(self.out_of_range(&point_key, item, "each number in [0, 1]"));
            }
            if let Some(prev) = points.last().map(|q: &[f32; K]| q[0])
                && p[0] <= prev
            {
                return Err(self.out_of_range(&point_key, item, format!("x greater than the previous point's x ({prev})")));
            }
            points.push(p);
        }
        Ok(points)
    }

    fn str_key<'t>(&self, t: &'t Table, key: &str, expected: &str) -> Result<Option<&'t str>, PresetError> {
        match t.get(key) {
            None => Ok(None),
            Some(Value::String(s)) => Ok(Some(s)),
            Some(other) => Err(self.wrong_type(key, expected, other)),
        }
    }

    /// Reads the registry row `row` from `t` (the row's key inside its table)
    /// into `p`; a missing key leaves `p` as it is.
    fn read_row(&self, t: &Table, row: &Param, p: &mut RenderParams) -> Result<(), PresetError> {
        let key = row.name();
        let Some(v) = t.get(key) else { return Ok(()) };
        match row.kind {
            Kind::Int { min, max, one_of, set, .. } => {
                let n = self.u32_key(t, key, 0, min..=max)?;
                if !one_of.is_empty() && !one_of.contains(&n) {
                    let list = one_of.iter().map(u32::to_string).collect::<Vec<_>>().join(", ");
                    return Err(self.out_of_range(key, v, format!("one of {list}")));
                }
                set(p, n);
            }
            Kind::Float { valid, set, .. } => set(p, self.f32_key(t, key, 0.0, valid.allowed, |x| valid.contains(x))?),
            Kind::Bool { set, .. } => match v {
                Value::Boolean(b) => set(p, *b),
                other => return Err(self.wrong_type(key, "a boolean (true or false)", other)),
            },
            Kind::Choice { names, set, .. } => {
                let list = names.join(" | ");
                let name = self.str_key(t, key, &format!("a string, one of {list}"))?.unwrap_or_default();
                let i = names.iter().position(|n| *n == name).ok_or_else(|| self.out_of_range(key, v, format!("one of {list}")))?;
                set(p, i);
            }
            Kind::Custom { .. } => unreachable!("{} is read by hand", row.key),
        }
        Ok(())
    }
}

/// Validates a whole table (the one code path of files and `--set`).
fn from_table(t: &Table, path: Option<&Path>) -> Result<RenderParams, PresetError> {
    let ctx = Ctx { path, prefix: "" };
    ctx.check_keys(t, &KEYS)?;
    let mut p = RenderParams::default();
    for row in PARAMS.iter().filter(|r| r.table().is_none()) {
        if row.is_generic() {
            ctx.read_row(t, row, &mut p)?;
        } else {
            read_custom(&ctx, t, row.key, &mut p)?;
        }
    }
    Ok(p)
}

/// Reads one key that the registry does not drive ([`Kind::Custom`]).
fn read_custom(ctx: &Ctx<'_>, t: &Table, key: &str, p: &mut RenderParams) -> Result<(), PresetError> {
    let path = ctx.path;
    match key {
        "version" => match t.get("version") {
            None | Some(Value::Integer(VERSION)) => {}
            Some(v @ Value::Integer(_)) => return Err(PresetError::BadVersion { path: ctx.path(), found: show(v) }),
            Some(other) => return Err(ctx.wrong_type("version", "the integer 1", other)),
        },
        "light_dir" => {
            // Normalized in f64 where it is used, so any finite non-zero f32s will do.
            p.light_dir =
                ctx.vec3_key(t, "light_dir", p.light_dir, "finite, with a non-zero length", |v| v.as_dvec3().try_normalize().is_some())?;
        }
        "background" => {
            let in_unit = |v: Vec3| v.to_array().iter().all(|c| (0.0..=1.0).contains(c));
            p.background = ctx.vec3_key(t, "background", p.background, "each component in [0, 1]", in_unit)?;
        }
        "volume" => {
            p.volume = match ctx.str_key(t, "volume", "a string (a path or builtin:house<N>)")? {
                None => None,
                Some("") => return Err(ctx.out_of_range("volume", &t["volume"], "a non-empty path or builtin:house<N>")),
                Some(s) => Some(s.to_string()),
            };
        }
        "description" => {
            p.description = match ctx.str_key(t, "description", "a string (one line)")? {
                None => None,
                Some(s) if s.contains(['\n', '\r']) => {
                    return Err(ctx.out_of_range("description", &t["description"], "a single line (no line breaks)"));
                }
                Some(s) => Some(s.to_string()),
            };
        }
        "iso_value" => {
            p.iso_value = match t.get("iso_value") {
                None => None,
                Some(v) => Some(ctx.number("iso_value", v, "a number (data units; RGBA volumes: an alpha in [0, 1])")?),
            };
        }
        "camera" => match t.get("camera") {
            None => {}
            Some(Value::Table(ct)) => p.camera = camera_from_table(ct, path)?,
            Some(other) => return Err(ctx.wrong_type("camera", "a table ([camera])", other)),
        },
        "transfer" => match t.get("transfer") {
            None => {}
            Some(Value::Table(tt)) => p.transfer = transfer_from_table(tt, path)?,
            Some(other) => return Err(ctx.wrong_type("transfer", "a table ([transfer])", other)),
        },
        "lighting" => match t.get("lighting") {
            None => {}
            Some(Value::Table(lt)) => {
                let ctx = Ctx { path, prefix: "lighting." };
                ctx.check_keys(lt, &LIGHTING_KEYS)?;
                for row in registry::table_rows("lighting") {
                    ctx.read_row(lt, row, p)?;
                }
            }
            Some(other) => return Err(ctx.wrong_type("lighting", "a table ([lighting])", other)),
        },
        "label_volume" => {
            p.label_volume = match ctx.str_key(t, "label_volume", "a string (a path relative to the preset)")? {
                None => None,
                Some("") => return Err(ctx.out_of_range("label_volume", &t["label_volume"], "a non-empty path")),
                Some(s) => Some(s.to_string()),
            };
        }
        "crop" => {
            if let Some(v) = t.get("crop") {
                p.crop = cut::read_crop(ctx, v)?;
            }
        }
        "clip" => {
            if let Some(v) = t.get("clip") {
                p.clip = cut::read_clip(ctx, v)?;
            }
        }
        "labels" => {
            if let Some(v) = t.get("labels") {
                p.labels = cut::read_labels(ctx, v)?;
            }
        }
        other => unreachable!("the registry's custom key {other} has no reader"),
    }
    Ok(())
}

fn transfer_from_table(t: &Table, path: Option<&Path>) -> Result<Transfer, PresetError> {
    let ctx = Ctx { path, prefix: "transfer." };
    ctx.check_keys(t, &TRANSFER_KEYS)?;
    let d = Transfer::default();
    let range = match t.get("range") {
        None => None,
        Some(v) => {
            let expected = "an array of 2 numbers [lo, hi] (data values, lo < hi)";
            let [lo, hi] = ctx.numbers::<2>("range", v, expected)?;
            if lo >= hi || !(hi - lo).is_finite() {
                let as_f64 = |i: usize| v.get(i).and_then(|x| x.as_float().or_else(|| x.as_integer().map(|n| n as f64)));
                let apart = matches!((as_f64(0), as_f64(1)), (Some(a), Some(b)) if a < b);
                let allowed = if apart {
                    "lo < hi as 32-bit floats, in which the data values are held"
                } else {
                    "lo < hi (data values at TF positions 0 and 1)"
                };
                return Err(ctx.out_of_range("range", v, allowed));
            }
            Some([lo, hi])
        }
    };
    Ok(Transfer {
        range,
        opacity: ctx.points::<2>(t, "opacity", &d.opacity, "[x, alpha]")?,
        color: ctx.points::<4>(t, "color", &d.color, "[x, r, g, b]")?,
        gradient_opacity: match t.contains_key("gradient_opacity") {
            false => None,
            true => Some(ctx.points::<2>(t, "gradient_opacity", &[], "[g, factor]")?),
        },
    })
}

fn camera_from_table(t: &Table, path: Option<&Path>) -> Result<Camera, PresetError> {
    let ctx = Ctx { path, prefix: "camera." };
    ctx.check_keys(t, &CAMERA_KEYS)?;
    let d = Camera::default();
    let any = |_: f32| true;
    Ok(Camera {
        yaw_deg: ctx.f32_key(t, "yaw_deg", d.yaw_deg, "any finite number", any)?,
        pitch_deg: ctx.f32_key(t, "pitch_deg", d.pitch_deg, "any finite number, clamped to [-89, 89] when used", any)?,
        distance: ctx.f32_key(t, "distance", d.distance, "> 0", |x| x > 0.0)?,
        fov_y_deg: ctx.f32_key(t, "fov_y_deg", d.fov_y_deg, "in (0, 180), exclusive", |x| x > 0.0 && x < 180.0)?,
        target: ctx.vec3_key(t, "target", d.target, "finite", |_| true)?,
    })
}

/// Why a value that reads as allowed may not be: a non-zero number that
/// rounds to 0 as the f32 the parameters hold (`gamma = 1e-300`).
fn rounding_note(v: &Value) -> &'static str {
    let vanishes = |v: &Value| matches!(v, Value::Float(f) if *f != 0.0 && *f as f32 == 0.0);
    let any = match v {
        Value::Array(items) => items.iter().any(vanishes),
        v => vanishes(v),
    };
    if any { " (numbers are held as 32-bit floats, and a non-zero number below about 1e-45 in size rounds to 0)" } else { "" }
}

/// "float 64.0", "string \"x\"", ... for wrong-type messages.
fn describe(v: &Value) -> String {
    let kind = match v {
        Value::String(_) => "string",
        Value::Integer(_) => "integer",
        Value::Float(_) => "float",
        Value::Boolean(_) => "boolean",
        Value::Datetime(_) => "datetime",
        Value::Array(a) => return format!("an array of {} ({})", a.len(), show(v)),
        Value::Table(_) => "table",
    };
    format!("{kind} {}", show(v))
}

/// A value as TOML-like text on one line, shortened if long.
fn show(v: &Value) -> String {
    let mut s = String::new();
    show_into(&mut s, v);
    if s.chars().count() > 80 {
        s = s.chars().take(77).collect::<String>() + "...";
    }
    s
}

fn show_into(out: &mut String, v: &Value) {
    match v {
        Value::String(s) => out.push_str(&quote(s)),
        Value::Integer(i) => {
            let _ = write!(out, "{i}");
        }
        Value::Float(f) => out.push_str(&fmt_f64(*f)),
        Value::Boolean(b) => {
            let _ = write!(out, "{b}");
        }
        Value::Datetime(d) => {
            let _ = write!(out, "{d}");
        }
        Value::Array(items) => {
            out.push('[');
            for (i, item) in items.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                show_into(out, item);
            }
            out.push(']');
        }
        Value::Table(t) => {
            out.push('{');
            for (i, (k, item)) in t.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                out.push_str(&one_line(k));
                out.push_str(" = ");
                show_into(out, item);
            }
            out.push('}');
        }
    }
}

fn fmt_f64(f: f64) -> String {
    if f.is_nan() {
        "nan".into()
    } else if f.is_infinite() {
        if f > 0.0 { "inf".into() } else { "-inf".into() }
    } else {
        let a = f.abs();
        let s = if a != 0.0 && !(1e-4..1e16).contains(&a) { format!("{f:e}") } else { format!("{f}") };
        if s.contains(['.', 'e', 'E']) { s } else { s + ".0" }
    }
}

// ---------------------------------------------------------------------------
// Writing.

/// An f32 as a TOML float: the shortest decimal that reads back to the same f32,
/// always with a fraction or an exponent (`16.0`, `-0.0`, `1e-7`).
fn fmt_f32(x: f32) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf".into() } else { "-inf".into() };
    }
    let a = x.abs();
    let s = if a != 0.0 && !(1e-4..1e16).contains(&a) { format!("{x:e}") } else { format!("{x}") };
    let s = if s.contains(['.', 'e', 'E']) { s } else { s + ".0" };
    // The reader gets an f64 (the TOML parser rounds the decimal to f64) and
    // narrows it to f32. That double rounding is wrong for a few shortest f32
    // decimals (e.g. 7.038531e-26): write those as the exact f64 value instead.
    if s.parse::<f64>().is_ok_and(|y| (y as f32).to_bits() == x.to_bits()) { s } else { fmt_f64(x as f64) }
}

fn fmt_points<const K: usize>(points: &[[f32; K]]) -> String {
    let items: Vec<String> = points.iter().map(|p| format!("[{}]", p.iter().map(|&c| fmt_f32(c)).collect::<Vec<_>>().join(", "))).collect();
    format!("[{}]", items.join(", "))
}

/// A TF point list as a TOML array of arrays (f32s widened exactly).
fn points_value<const K: usize>(points: &[[f32; K]]) -> Value {
    Value::Array(points.iter().map(|p| Value::Array(p.iter().map(|&c| Value::Float(c as f64)).collect())).collect())
}

fn fmt_vec3(v: Vec3) -> String {
    format!("[{}, {}, {}]", fmt_f32(v.x), fmt_f32(v.y), fmt_f32(v.z))
}

/// A TOML basic string.
fn quote(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if c.is_control() => {
                let _ = write!(out, "\\u{:04X}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// The preset text of `p`: every key in SPEC §4 order, `[camera]` last; reads
/// back to exactly `p`.
pub fn to_toml_string(p: &RenderParams) -> String {
    let mut s = String::new();
    for row in PARAMS.iter().filter(|r| r.table().is_none()) {
        if row.is_generic() {
            if row.write == Write::Always || !row.is_default(p) {
                let _ = writeln!(s, "{} = {}", row.key, row_text(row, p));
            }
        } else {
            write_custom(&mut s, row.key, p);
        }
    }
    s
}

/// A generic row's value as TOML text.
fn row_text(row: &Param, p: &RenderParams) -> String {
    match row.kind {
        Kind::Int { get, .. } => get(p).to_string(),
        Kind::Float { get, .. } => fmt_f32(get(p)),
        Kind::Bool { get, .. } => get(p).to_string(),
        Kind::Choice { names, get, .. } => quote(names[get(p)]),
        Kind::Custom { .. } => unreachable!("{} is written by hand", row.key),
    }
}

/// A generic row's value as a TOML value (f32s widened exactly).
fn row_value(row: &Param, p: &RenderParams) -> Value {
    match row.kind {
        Kind::Int { get, .. } => Value::Integer(get(p).into()),
        Kind::Float { get, .. } => Value::Float(get(p) as f64),
        Kind::Bool { get, .. } => Value::Boolean(get(p)),
        Kind::Choice { names, get, .. } => Value::String(names[get(p)].into()),
        Kind::Custom { .. } => unreachable!("{} is written by hand", row.key),
    }
}

/// Writes a key that the registry does not drive ([`Kind::Custom`]).
fn write_custom(s: &mut String, key: &str, p: &RenderParams) {
    match key {
        "version" => {
            let _ = writeln!(s, "version = {VERSION}");
        }
        "light_dir" => {
            let _ = writeln!(s, "light_dir = {}", fmt_vec3(p.light_dir));
        }
        "background" => {
            let _ = writeln!(s, "background = {}", fmt_vec3(p.background));
        }
        "volume" => {
            if let Some(v) = &p.volume {
                let _ = writeln!(s, "volume = {}", quote(v));
            }
        }
        "description" => {
            if let Some(d) = &p.description {
                let _ = writeln!(s, "description = {}", quote(d));
            }
        }
        "iso_value" => {
            if let Some(v) = p.iso_value {
                let _ = writeln!(s, "iso_value = {}", fmt_f32(v));
            }
        }
        "transfer" => {
            if p.transfer != Transfer::default() {
                let tf = &p.transfer;
                let _ = writeln!(s, "\n[transfer]");
                if let Some([lo, hi]) = tf.range {
                    let _ = writeln!(s, "range = [{}, {}]", fmt_f32(lo), fmt_f32(hi));
                }
                let _ = writeln!(s, "opacity = {}", fmt_points(&tf.opacity));
                let _ = writeln!(s, "color = {}", fmt_points(&tf.color));
                if let Some(points) = &tf.gradient_opacity {
                    let _ = writeln!(s, "gradient_opacity = {}", fmt_points(points));
                }
            }
        }
        "lighting" => {
            // All of the table's keys, when any of them differs from its default.
            if registry::table_rows("lighting").any(|r| !r.is_default(p)) {
                let _ = writeln!(s, "\n[lighting]");
                for row in registry::table_rows("lighting") {
                    let _ = writeln!(s, "{} = {}", row.name(), row_text(row, p));
                }
            }
        }
        "camera" => {
            let c = &p.camera;
            let _ = writeln!(s, "\n[camera]");
            let _ = writeln!(s, "yaw_deg = {}", fmt_f32(c.yaw_deg));
            let _ = writeln!(s, "pitch_deg = {}", fmt_f32(c.pitch_deg));
            let _ = writeln!(s, "distance = {}", fmt_f32(c.distance));
            let _ = writeln!(s, "fov_y_deg = {}", fmt_f32(c.fov_y_deg));
            let _ = writeln!(s, "target = {}", fmt_vec3(c.target));
        }
        "label_volume" | "crop" | "clip" | "labels" => cut::write(s, key, p),
        other => unreachable!("the registry's custom key {other} has no writer"),
    }
}

/// Writes `p` to `path` atomically (a temporary file in the same directory,
/// then a rename), so a failure never leaves a half-written file.
pub fn save(path: &Path, p: &RenderParams) -> Result<(), PresetError> {
    let text = to_toml_string(p);
    crate::atomic_file::write_atomically(path, |w| w.write_all(text.as_bytes())).map_err(|source| PresetError::Io {
        path: path.to_path_buf(),
        action: "write",
        source,
    })
}

// ---------------------------------------------------------------------------
// --set key=value.

/// `p` as a TOML table with every key (f32s widened exactly).
fn to_table(p: &RenderParams) -> Table {
    let f = |x: f32| Value::Float(x as f64);
    let v3 = |v: Vec3| Value::Array(v.to_array().iter().map(|&c| f(c)).collect());
    let mut t = Table::new();
    for row in PARAMS.iter().filter(|r| r.table().is_none()) {
        let value = match row.key {
            _ if row.is_generic() => row_value(row, p),
            "version" => Value::Integer(VERSION),
            "light_dir" => v3(p.light_dir),
            "background" => v3(p.background),
            "volume" => match &p.volume {
                Some(v) => Value::String(v.clone()),
                None => continue,
            },
            "description" => match &p.description {
                Some(d) => Value::String(d.clone()),
                None => continue,
            },
            "iso_value" => match p.iso_value {
                Some(v) => f(v),
                None => continue,
            },
            "transfer" => {
                let mut tt = Table::new();
                if let Some(r) = p.transfer.range {
                    tt.insert("range".into(), Value::Array(r.iter().map(|&c| f(c)).collect()));
                }
                tt.insert("opacity".into(), points_value(&p.transfer.opacity));
                tt.insert("color".into(), points_value(&p.transfer.color));
                if let Some(points) = &p.transfer.gradient_opacity {
                    tt.insert("gradient_opacity".into(), points_value(points));
                }
                Value::Table(tt)
            }
            "lighting" => Value::Table(registry::table_rows("lighting").map(|r| (r.name().to_owned(), row_value(r, p))).collect()),
            "camera" => {
                let c = &p.camera;
                let mut ct = Table::new();
                ct.insert("yaw_deg".into(), f(c.yaw_deg));
                ct.insert("pitch_deg".into(), f(c.pitch_deg));
                ct.insert("distance".into(), f(c.distance));
                ct.insert("fov_y_deg".into(), f(c.fov_y_deg));
                ct.insert("target".into(), v3(c.target));
                Value::Table(ct)
            }
            "label_volume" | "crop" | "clip" | "labels" => match cut::value(row.key, p) {
                Some(v) => v,
                None => continue,
            },
            other => unreachable!("the registry's custom key {other} has no table form"),
        };
        t.insert(row.key.into(), value);
    }
    t
}

/// Applies one CLI `--set key=value` (SPEC §5). The key is dotted
/// (`camera.yaw_deg`); the value is a TOML value or else a bare string. The
/// result is validated exactly like a preset file; on error `p` is unchanged.
pub fn apply_set(p: &mut RenderParams, assignment: &str) -> Result<(), PresetError> {
    let bad = |reason: &str| PresetError::BadAssignment { assignment: one_line(assignment), reason: reason.into() };
    let (key, raw) = assignment.split_once('=').ok_or_else(|| bad("expected key=value (e.g. camera.yaw_deg=30)"))?;
    let key = key.trim();
    let raw = raw.trim();
    if key.is_empty() {
        return Err(bad("the key is empty (expected key=value)"));
    }
    let segments: Vec<&str> = key.split('.').map(str::trim).collect();
    if segments.iter().any(|s| s.is_empty()) {
        return Err(bad("the key has an empty part (expected e.g. camera.yaw_deg)"));
    }
    let row = registry::param(&segments.join("."));
    let takes_string = row.is_some_and(Param::takes_string);
    let value = match raw.parse::<Value>() {
        // Keys whose value is a string take a TOML string, or else the raw text.
        Ok(value) if takes_string && !value.is_str() => Value::String(raw.to_string()),
        Ok(value) => value,
        // A number TOML cannot hold (`1e400`, an integer past 64 bits) is not a bare word.
        Err(_) if !takes_string && raw.parse::<f64>().is_ok() => {
            return Err(bad(&format!("{raw} is beyond the numbers TOML holds (64-bit integers and floats)")));
        }
        Err(_) => Value::String(raw.to_string()),
    };

    let mut table = to_table(p);
    let (last, parents) = segments.split_last().expect("at least one segment");
    let mut cur = &mut table;
    let mut prefix = String::new();
    for seg in parents {
        let allowed = |t: &Table, prefix: &str| t.keys().map(|k| format!("{prefix}{k}")).collect::<Vec<_>>().join(", ");
        let here = allowed(cur, &prefix);
        match cur.get_mut(*seg) {
            Some(Value::Table(t)) => cur = t,
            Some(_) => {
                return Err(PresetError::UnknownKey {
                    path: None,
                    key: one_line(key),
                    allowed: format!("none, {prefix}{seg} has no sub-keys"),
                });
            }
            None => return Err(PresetError::UnknownKey { path: None, key: one_line(key), allowed: here }),
        }
        prefix.push_str(seg);
        prefix.push('.');
    }
    cur.insert(last.to_string(), value);
    // A key set by hand turns off the switch that would override it (the
    // shadow mip turns `shadow_mip_auto` off), as the workbench's control does.
    if let Some(switch) = row.and_then(|row| row.turns_off) {
        table.insert(switch.to_owned(), Value::Boolean(false));
    }
    *p = from_table(&table, None)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cut::{ClipPlane, Crop, Labels};
    use crate::params::{Accel, Classification, Lighting, Lod, Mode, Skipping, Stage};

    fn err(text: &str) -> String {
        let e = from_toml_str(text, Some(Path::new("presets/test.toml"))).expect_err(text);
        let msg = e.to_string();
        assert!(!msg.contains('\n'), "multi-line message: {msg}");
        assert!(msg.starts_with("presets/test.toml"), "no file in: {msg}");
        msg
    }

    fn assert_contains(msg: &str, parts: &[&str]) {
        for p in parts {
            assert!(msg.contains(p), "{msg:?} does not contain {p:?}");
        }
    }

    fn params(text: &str) -> RenderParams {
        from_toml_str(text, None).unwrap_or_else(|e| panic!("{text}: {e}"))
    }

    #[test]
    fn empty_file_gives_defaults() {
        assert_eq!(params(""), RenderParams::default());
        assert_eq!(params("version = 1\n"), RenderParams::default());
        assert_eq!(params("[camera]\n"), RenderParams::default());
    }

    #[test]
    fn spec_example_gives_defaults() {
        let text = r#"
version = 1
stage = "shadows"        # box | texture | average | composite | shadows
density = 16.0           # C, >= 0
steps = 64               # N, 1..=4096
shadow_steps = 16        # S, 1..=1024
shadow_mip = 4           # M, 0..=levels-1 (clamped to the last level, with a warning)
light_dir = [0.70710677, 0.70710677, 0.0]   # towards the light, any non-zero length
gamma = 2.2              # > 0
background = [0.8, 0.8, 1.0]
# volume = "house64"

[camera]
yaw_deg = 0.0
pitch_deg = 0.0
distance = 3.0           # > 0
fov_y_deg = 90.0         # (0, 180)
target = [0.0, 0.0, 0.0]
"#;
        assert_eq!(params(text), RenderParams::default());
    }

    #[test]
    fn values_are_read() {
        let p = params(
            "stage = \"box\"\nmode = \"naive\"\ndensity = 3.5\nsteps = 4096\nshadow_steps = 1\nshadow_mip = 0\n\
             light_dir = [0, -1, 0]\ngamma = 1\nbackground = [0, 0.5, 1]\nvolume = \"builtin:house64\"\n\
             description = \"hi\"\n[camera]\nyaw_deg = -30\npitch_deg = 120\ndistance = 0.5\nfov_y_deg = 179.5\ntarget = [1, 2.5, -3]\n",
        );
        assert_eq!(p.stage, Stage::Box);
        assert_eq!(p.mode, Mode::Naive);
        assert_eq!(p.density, 3.5);
        assert_eq!((p.steps, p.shadow_steps, p.shadow_mip), (4096, 1, 0));
        assert_eq!(p.light_dir, Vec3::new(0.0, -1.0, 0.0));
        assert_eq!(p.gamma, 1.0);
        assert_eq!(p.background, Vec3::new(0.0, 0.5, 1.0));
        assert_eq!(p.volume.as_deref(), Some("builtin:house64"));
        assert_eq!(p.description.as_deref(), Some("hi"));
        assert_eq!(p.camera.yaw_deg, -30.0);
        assert_eq!(p.camera.pitch_deg, 120.0, "pitch is clamped where used, not here");
        assert_eq!(p.camera.distance, 0.5);
        assert_eq!(p.camera.fov_y_deg, 179.5);
        assert_eq!(p.camera.target, Vec3::new(1.0, 2.5, -3.0));
    }

    #[test]
    fn all_stage_and_mode_names() {
        for s in Stage::ALL {
            assert_eq!(params(&format!("stage = \"{}\"", s.name())).stage, s);
        }
        for m in Mode::ALL {
            assert_eq!(params(&format!("mode = \"{}\"", m.name())).mode, m);
        }
        let msg = err("stage = \"shadow\"");
        assert_contains(&msg, &["stage", "\"shadow\"", "box | texture | average | composite | shadows"]);
        let msg = err("stage = 5");
        assert_contains(&msg, &["stage", "wrong type", "box | texture | average | composite | shadows", "integer 5"]);
        let msg = err("mode = \"quick\"");
        assert_contains(&msg, &["mode", "naive | faithful | fast"]);
    }

    #[test]
    fn ints_for_floats_but_not_floats_for_ints() {
        assert_eq!(params("density = 16").density, 16.0);
        assert_eq!(params("gamma = 2").gamma, 2.0);
        assert_eq!(params("[camera]\ndistance = 4").camera.distance, 4.0);
        let msg = err("steps = 64.0");
        assert_contains(&msg, &["steps", "wrong type", "integer in 1..=4096", "float 64.0"]);
        let msg = err("shadow_steps = 1e1");
        assert_contains(&msg, &["shadow_steps", "integer in 1..=1024"]);
        let msg = err("shadow_mip = \"4\"");
        assert_contains(&msg, &["shadow_mip", "integer in 0..=15", "string \"4\""]);
        let msg = err("density = \"16\"");
        assert_contains(&msg, &["density", "wrong type", "a number"]);
        let msg = err("density = true");
        assert_contains(&msg, &["density", "boolean true"]);
    }

    #[test]
    fn out_of_range_messages() {
        let cases: &[(&str, &[&str])] = &[
            ("density = -1", &["density = -1 is out of range: allowed >= 0"]),
            ("density = -0.5", &["density = -0.5", ">= 0"]),
            ("density = 2e6", &["density", "<= 1e6"]),
            ("steps = 0", &["steps = 0 is out of range: allowed 1..=4096"]),
            ("steps = 4097", &["steps = 4097", "1..=4096"]),
            ("steps = -3", &["steps = -3", "1..=4096"]),
            ("steps = 99999999999", &["steps = 99999999999", "1..=4096"]),
            ("shadow_steps = 0", &["shadow_steps = 0", "1..=1024"]),
            ("shadow_steps = 1025", &["shadow_steps = 1025", "1..=1024"]),
            ("shadow_mip = -1", &["shadow_mip = -1", "0..=15"]),
            ("shadow_mip = 16", &["shadow_mip = 16", "0..=15"]),
            ("gamma = 0", &["gamma = 0", "> 0"]),
            ("gamma = -2.2", &["gamma = -2.2", "> 0"]),
            ("gamma = 1e-40", &["gamma", "> 0"]),
            ("gamma = 101", &["gamma = 101", "<= 100"]),
            ("light_dir = [0, 0, 0]", &["light_dir = [0, 0, 0]", "non-zero length"]),
            ("light_dir = [1e-50, 0, 0]", &["light_dir", "non-zero length", "rounds to 0"]),
            ("gamma = 1e-300", &["gamma", "> 0", "rounds to 0"]),
            ("background = [1.5, 0, 0]", &["background = [1.5, 0, 0]", "[0, 1]"]),
            ("background = [0, -0.1, 0]", &["background", "[0, 1]"]),
            ("volume = \"\"", &["volume", "non-empty"]),
            ("description = \"two\\nlines\"", &["description", "\"two\\nlines\"", "single line"]),
            ("[camera]\ndistance = 0", &["camera.distance = 0 is out of range: allowed > 0"]),
            ("[camera]\ndistance = -3", &["camera.distance = -3", "> 0"]),
            ("[camera]\nfov_y_deg = 180", &["camera.fov_y_deg = 180", "(0, 180)"]),
            ("[camera]\nfov_y_deg = 0.0", &["camera.fov_y_deg = 0.0", "(0, 180)"]),
            ("[transfer]\nrange = [3, 3]", &["transfer.range = [3, 3]", "lo < hi (data values"]),
            ("[transfer]\nrange = [300000000, 300000001]", &["transfer.range = [300000000, 300000001]", "lo < hi as 32-bit floats"]),
        ];
        for (text, parts) in cases {
            let msg = err(text);
            assert_contains(&msg, parts);
            assert!(msg.contains("out of range"), "{msg}");
        }
    }

    #[test]
    fn boundaries_are_accepted() {
        params("density = 0\nsteps = 1\nshadow_steps = 1024\nshadow_mip = 15\ngamma = 100\nbackground = [0, 1, 1]");
        params("density = 1e6\nsteps = 4096\nshadow_mip = 0\ngamma = 0.001\nlight_dir = [1e-20, 0, 0]");
        params("[camera]\nfov_y_deg = 0.001\npitch_deg = -1000\nyaw_deg = 7200\ndistance = 1e-3");
        // Their squared lengths leave the f32 range; they normalize in f64.
        for text in ["light_dir = [1e-30, 0, 0]", "light_dir = [1e20, 1e20, 0]", "light_dir = [3e38, -3e38, 1e-44]"] {
            let p = params(text);
            let unit = p.unit_light_dir();
            assert!(unit.is_finite() && (unit.length() - 1.0).abs() < 1e-6, "{text}: {unit}");
        }
    }

    #[test]
    fn wrong_shapes() {
        let msg = err("light_dir = [1, 0]");
        assert_contains(&msg, &["light_dir", "array of 3 numbers", "[1, 0]"]);
        let msg = err("light_dir = [1, 0, 0, 0]");
        assert_contains(&msg, &["light_dir", "array of 3 numbers"]);
        let msg = err("light_dir = [1, \"a\", 0]");
        assert_contains(&msg, &["light_dir", "array of 3 numbers"]);
        let msg = err("background = 0.5");
        assert_contains(&msg, &["background", "array of 3 numbers", "[0, 1]", "float 0.5"]);
        let msg = err("camera = 3");
        assert_contains(&msg, &["camera", "a table"]);
        let msg = err("[[camera]]\ndistance = 3");
        assert_contains(&msg, &["camera", "a table"]);
        let msg = err("[camera]\ntarget = 0");
        assert_contains(&msg, &["camera.target", "array of 3 numbers"]);
        let msg = err("volume = 64");
        assert_contains(&msg, &["volume", "a string"]);
        let msg = err("description = [\"a\"]");
        assert_contains(&msg, &["description", "a string"]);
    }

    #[test]
    fn nan_and_inf_are_rejected() {
        let cases: &[(&str, &str)] = &[
            ("density = nan", "density = nan"),
            ("density = inf", "density = inf"),
            ("density = 1e39", "density = 1e39"),
            ("gamma = -inf", "gamma = -inf"),
            ("light_dir = [nan, 1, 0]", "light_dir = [nan, 1, 0]"),
            ("background = [0, inf, 0]", "background = [0, inf, 0]"),
            ("[camera]\nyaw_deg = nan", "camera.yaw_deg = nan"),
            ("[camera]\npitch_deg = +inf", "camera.pitch_deg = inf"),
            ("[camera]\ndistance = inf", "camera.distance = inf"),
            ("[camera]\ntarget = [0, 0, -nan]", "camera.target"),
        ];
        for (text, part) in cases {
            let e = from_toml_str(text, Some(Path::new("x.toml"))).expect_err(text);
            assert!(matches!(e, PresetError::NotFinite { .. }), "{text}: {e:?}");
            assert_contains(&e.to_string(), &["x.toml: ", part, "not a finite number"]);
        }
    }

    #[test]
    fn unknown_keys() {
        let msg = err("densty = 3");
        assert_contains(&msg, &["unknown key densty", "density", "camera"]);
        let msg = err("[camera]\nroll_deg = 3");
        assert_contains(&msg, &["unknown key camera.roll_deg", "camera.yaw_deg", "camera.target"]);
        let msg = err("[light]\ndir = [0, 1, 0]");
        assert_contains(&msg, &["unknown key light"]);
        let e = from_toml_str("[camera]\nroll_deg = 3", None).unwrap_err();
        assert_eq!(e.key(), Some("camera.roll_deg"));
        assert_eq!(e.path(), None);
    }

    #[test]
    fn versions() {
        assert_eq!(params("version = 1"), RenderParams::default());
        let msg = err("version = 2");
        assert_contains(&msg, &["version = 2", "allowed 1"]);
        let msg = err("version = 0");
        assert_contains(&msg, &["version = 0", "allowed 1"]);
        let msg = err("version = 1.0");
        assert_contains(&msg, &["version", "the integer 1"]);
        let msg = err("version = \"1\"");
        assert_contains(&msg, &["version", "the integer 1"]);
    }

    #[test]
    fn toml_syntax_errors_are_one_line_with_position() {
        let msg = err("steps = 64\ndensity = = 3\n");
        assert_contains(&msg, &["presets/test.toml: invalid TOML at line 2"]);
        let msg = err("steps = 64\nsteps = 65\n");
        assert_contains(&msg, &["invalid TOML", "line 2"]);
        let msg = err("stage = \"unterminated\n");
        assert_contains(&msg, &["invalid TOML"]);
    }

    #[test]
    fn io_error_names_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("missing.toml");
        let e = load(&path).unwrap_err();
        assert!(matches!(e, PresetError::Io { .. }));
        let msg = e.to_string();
        assert_contains(&msg, &["missing.toml", "cannot read"]);
        assert!(!msg.contains('\n'));
    }

    fn weird() -> RenderParams {
        RenderParams {
            stage: Stage::Average,
            mode: Mode::Fast,
            density: 1e-7,
            steps: 4096,
            shadow_steps: 1,
            shadow_mip: 15,
            shadow_mip_auto: true,
            light_dir: Vec3::new(-0.0, 123456.78, 1e-30),
            gamma: 0.1 + 0.2,
            background: Vec3::new(1.0 / 3.0, 0.0, 1.0),
            camera: Camera {
                yaw_deg: -0.0,
                pitch_deg: 89.99999,
                distance: f32::MAX,
                fov_y_deg: 179.99998,
                target: Vec3::new(f32::MIN_POSITIVE, -1.0e-45, 16777216.0),
            },
            volume: Some("dir with spaces/\"q\" \\ é\t.raw".into()),
            description: Some("a \"quoted\" one-liner \\ with # and ' and unicode ✓".into()),
            accel: Accel {
                jitter: true,
                jitter_seed: u32::MAX,
                early_termination: true,
                termination_threshold: 0.999_999,
                skipping: Skipping::Cells,
                macrocell_size: 16,
                light_volume_size: 512,
                jitter_frame: 0,
            },
            shading: true,
            iso_value: Some(-1.0e-38),
            lighting: Lighting { ambient: 0.0, diffuse: 1000.0, specular: 1.0 / 3.0, shininess: 1.0 },
            transfer: Transfer {
                range: Some([-3071.5, 1e9]),
                opacity: vec![[0.0, 1.0], [1.0 / 3.0, 0.0], [0.33333337, 1e-7], [1.0, 0.5]],
                color: vec![[0.1, 0.2, 0.3, 0.4]],
                gradient_opacity: Some(vec![[0.0, 0.0], [0.05, 0.3], [1.0, 1.0]]),
            },
            time: 7,
            label_volume: Some("seg \"1\".nii.gz".into()),
            crop: Crop { min: Vec3::new(0.1, 0.0, 1.0 / 3.0), max: Vec3::new(0.9, 1e-7, 1.0) },
            clip: vec![
                ClipPlane { normal: Vec3::new(1.0, 0.5, -0.0), offset: 0.1 },
                ClipPlane { normal: Vec3::new(0.0, 0.0, -1e-30), offset: -1e9 },
            ],
            labels: Labels {
                mix: 0.7,
                only: true,
                hidden: vec![2, 65535],
                colors: vec![(3, [1.0, 0.2, 0.6])],
                opacity: vec![(12, 0.3), (1, 0.0)],
                names: vec![(1, "liver \"left\"".into())],
            },
            classification: Classification::Preintegrated,
            accumulate: 1024,
            lod: Lod::Auto,
            gpu_budget_mb: 1 << 30,
            ram_budget_mb: 16,
        }
    }

    #[test]
    fn cut_keys() {
        let p = params(
            "time = 2\nlabel_volume = \"seg.nii.gz\"\n[crop]\nmin = [0.25, 0.2, 0.3]\n[[clip]]\nnormal = [1.0, 0.5, 0.0]\noffset = 0.1\n[labels]\nhidden = [2]\ncolors = [[3, 1.0, 0.2, 0.6]]\n",
        );
        assert_eq!((p.time, p.label_volume.as_deref()), (2, Some("seg.nii.gz")));
        assert_eq!((p.crop.min, p.crop.max), (Vec3::new(0.25, 0.2, 0.3), Vec3::ONE));
        assert_eq!(p.clip, vec![ClipPlane { normal: Vec3::new(1.0, 0.5, 0.0), offset: 0.1 }]);
        assert_eq!((p.labels.hidden.clone(), p.labels.colors.clone(), p.labels.mix), (vec![2], vec![(3, [1.0, 0.2, 0.6])], 1.0));
        assert_contains(&err("[crop]\nmin = [0.5, 0.0, 0.0]\nmax = [0.5, 1.0, 1.0]"), &["crop.max", "min < max"]);
        assert_contains(&err("[crop]\nmin = [-0.5, 0.0, 0.0]"), &["crop.min", "[0, 1]"]);
        assert_contains(&err("[[clip]]\nnormal = [0.0, 0.0, 0.0]"), &["clip[0].normal", "non-zero"]);
        assert_contains(&err("[[clip]]\noffset = 1.0"), &["clip[0].normal", "required"]);
        assert_contains(&err("[[clip]]\nnormal = [1, 0, 0]\nfoo = 1"), &["clip[0].foo"]);
        let seven = "[[clip]]\nnormal = [1, 0, 0]\n".repeat(7);
        assert_contains(&err(&seven), &["clip", "at most 6 planes"]);
        assert_contains(&err("[labels]\nhidden = [0]"), &["labels.hidden[0]", "1..="]);
        assert_contains(&err("[labels]\nhidden = [-1]"), &["labels.hidden[0]"]);
        assert_contains(&err("[labels]\nhidden = [1.5]"), &["labels.hidden[0]", "integer"]);
        assert_contains(&err("[labels]\ncolors = [[3, 1.0, 2.0, 0.0]]"), &["labels.colors[0]", "[0, 1]"]);
        assert_contains(&err("[labels]\nopacity = [[3, 0.5], [3, 0.2]]"), &["labels.opacity[1]", "once"]);
        assert_contains(&err("[labels]\nmix = 2"), &["labels.mix", "[0, 1]"]);
        assert_contains(&err("[transfer]\ngradient_opacity = [[0.5, 0.0], [0.2, 1.0]]"), &["transfer.gradient_opacity[1]"]);
        assert_contains(&err("time = -1"), &["time"]);
    }

    #[test]
    fn cut_keys_can_be_set() {
        let mut p = RenderParams::default();
        apply_set(&mut p, "crop.min=[0.25, 0.2, 0.3]").unwrap();
        assert_eq!(p.crop.min, Vec3::new(0.25, 0.2, 0.3));
        apply_set(&mut p, "labels.hidden=[2]").unwrap();
        assert_eq!(p.labels.hidden, vec![2]);
        apply_set(&mut p, "clip=[{normal = [1.0, 0.5, 0.0], offset = 0.1}]").unwrap();
        assert_eq!(p.clip, vec![ClipPlane { normal: Vec3::new(1.0, 0.5, 0.0), offset: 0.1 }]);
        apply_set(&mut p, "time=3").unwrap();
        assert_eq!(p.time, 3);
        let before = p.clone();
        assert!(apply_set(&mut p, "crop.max=[0.1, 1, 1]").unwrap_err().to_string().contains("crop.max"));
        assert_eq!(p, before);
    }

    #[test]
    fn project_keys() {
        let p = params(
            "jitter = true\nskipping = \"cells\"\nmacrocell_size = 4\nlight_volume_size = 128\nearly_termination = true\ntermination_threshold = 0.95\n",
        );
        assert!(p.accel.jitter && p.accel.early_termination);
        assert_eq!((p.accel.skipping, p.accel.macrocell_size, p.accel.light_volume_size), (Skipping::Cells, 4, 128));
        assert_eq!(p.accel.termination_threshold, 0.95);
        assert_contains(&err("macrocell_size = 5"), &["macrocell_size", "one of 4, 8, 16, 32"]);
        assert_contains(&err("skipping = \"fast\""), &["skipping", "off | range | cells | both"]);
        assert_contains(&err("termination_threshold = 0.0"), &["termination_threshold", "(0, 1]"]);
        assert_contains(&err("jitter = 1"), &["jitter", "boolean"]);
        assert_contains(&err("light_volume_size = 4"), &["light_volume_size", "8..=512"]);
        // Defaults are not written, so SPEC-only presets stay SPEC-only.
        assert!(!to_toml_string(&RenderParams::default()).contains("jitter"));
        let mut q = RenderParams::default();
        apply_set(&mut q, "skipping=both").unwrap();
        assert_eq!(q.accel.skipping, Skipping::Both);
        // Setting the shadow mip turns its auto switch off, as the workbench's slider does.
        let mut auto = RenderParams { shadow_mip_auto: true, ..RenderParams::default() };
        apply_set(&mut auto, "shadow_mip=1").unwrap();
        assert_eq!((auto.shadow_mip, auto.shadow_mip_auto), (1, false));
        apply_set(&mut auto, "shadow_mip_auto=true").unwrap();
        assert!(auto.shadow_mip_auto);
        // A number TOML cannot hold is not taken as a bare word.
        let err = apply_set(&mut auto, "steps=99999999999999999999").unwrap_err().to_string();
        assert!(err.contains("beyond the numbers TOML holds"), "{err}");
    }

    fn assert_bits_eq(a: &RenderParams, b: &RenderParams) {
        assert_eq!(a, b);
        let bits = |p: &RenderParams| {
            let c = &p.camera;
            let mut v = vec![p.density, p.gamma, c.yaw_deg, c.pitch_deg, c.distance, c.fov_y_deg];
            v.extend(p.light_dir.to_array());
            v.extend(p.background.to_array());
            v.extend(c.target.to_array());
            v.into_iter().map(f32::to_bits).collect::<Vec<_>>()
        };
        assert_eq!(bits(a), bits(b));
    }

    #[test]
    fn round_trip_defaults_and_weird() {
        let d = RenderParams::default();
        let text = to_toml_string(&d);
        assert_bits_eq(&params(&text), &d);
        assert!(text.contains("light_dir = [0.70710677, 0.70710677, 0.0]"), "{text}");
        assert!(text.contains("density = 16.0\n"), "{text}");
        assert!(text.contains("gamma = 2.2\n"), "{text}");
        assert!(!text.contains("volume") && !text.contains("description"));
        assert!(text.trim_end().ends_with("target = [0.0, 0.0, 0.0]"));

        let w = weird();
        let text = to_toml_string(&w);
        assert_bits_eq(&params(&text), &w);
        assert!(text.contains("density = 1e-7\n"), "{text}");
        assert!(text.contains("yaw_deg = -0.0\n"), "{text}");
        assert!(text.contains("123456.78"), "{text}");
    }

    #[test]
    fn written_keys_are_in_spec_order() {
        let text = to_toml_string(&weird());
        let keys: Vec<&str> = text.lines().filter_map(|l| l.split_once(" = ").map(|(k, _)| k)).collect();
        let tables = ["transfer", "lighting", "crop", "clip", "labels", "camera"];
        let mut expected: Vec<&str> = KEYS.iter().copied().filter(|k| !tables.contains(k)).collect();
        expected.extend(TRANSFER_KEYS);
        expected.extend(LIGHTING_KEYS);
        expected.extend(cut::CROP_KEYS);
        expected.extend(cut::CLIP_KEYS.repeat(2));
        expected.extend(cut::LABELS_KEYS);
        expected.extend(CAMERA_KEYS);
        assert_eq!(keys, expected);
        assert!(text.contains("\n[transfer]\n") && text.contains("\n[lighting]\n") && text.contains("\n[camera]\n"));
    }

    #[test]
    fn f32_round_trip_sampled() {
        // Spread over all bit patterns; the TOML reader parses as f64, then
        // narrows. An exhaustive offline run over all 2^32 patterns found only
        // +-7.038531e-26 where the shortest f32 decimal fails through f64; those
        // take the exact-f64 fallback of fmt_f32 (checked below).
        let mut bits: u32 = 0x9E37_79B9;
        for i in 0..200_000u32 {
            bits = bits.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let b = if i % 2 == 0 { bits } else { i.wrapping_mul(21_475) };
            let x = f32::from_bits(b);
            if !x.is_finite() {
                continue;
            }
            let s = fmt_f32(x);
            let t: Table = format!("x = {s}").parse().unwrap();
            let y = t["x"].as_float().unwrap() as f32;
            assert_eq!(y.to_bits(), x.to_bits(), "{x:?} written as {s}");
        }
        for x in [7.038531e-26f32, 0.0, -0.0, 1.0, 16.0, 1e16, 9.999999e15, 1e-4, 9.9999e-5, f32::MAX, f32::MIN, f32::EPSILON, 1e-45] {
            let s = fmt_f32(x);
            let t: Table = format!("x = {s}").parse().unwrap();
            assert!(t["x"].is_float(), "{s}");
            assert_eq!((t["x"].as_float().unwrap() as f32).to_bits(), x.to_bits(), "{s}");
        }
    }

    #[test]
    fn save_is_atomic_and_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.toml");
        let w = weird();
        save(&path, &w).unwrap();
        assert_bits_eq(&load(&path).unwrap(), &w);
        save(&path, &RenderParams::default()).unwrap();
        assert_eq!(load(&path).unwrap(), RenderParams::default());
        // Only the preset is left in the directory: no temporary files.
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, vec![std::ffi::OsString::from("p.toml")]);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt as _;
            let mode = std::fs::metadata(&path).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode, 0o644);
        }
        // A directory that does not exist: an error naming the file, nothing written.
        let bad = dir.path().join("no/such/dir/p.toml");
        let e = save(&bad, &w).unwrap_err();
        assert_contains(&e.to_string(), &["p.toml", "cannot write"]);
        assert!(!bad.exists());
    }

    #[test]
    fn apply_set_cases() {
        let mut p = RenderParams::default();
        apply_set(&mut p, "camera.yaw_deg=30").unwrap();
        assert_eq!(p.camera.yaw_deg, 30.0);
        apply_set(&mut p, "stage=box").unwrap();
        assert_eq!(p.stage, Stage::Box);
        apply_set(&mut p, "stage=\"texture\"").unwrap();
        assert_eq!(p.stage, Stage::Texture);
        apply_set(&mut p, "light_dir=[0, 1, 0]").unwrap();
        assert_eq!(p.light_dir, Vec3::Y);
        apply_set(&mut p, " background = [1,1,1] ").unwrap();
        assert_eq!(p.background, Vec3::ONE);
        apply_set(&mut p, "steps=128").unwrap();
        assert_eq!(p.steps, 128);
        apply_set(&mut p, "density=2.5").unwrap();
        assert_eq!(p.density, 2.5);
        apply_set(&mut p, "mode=naive").unwrap();
        assert_eq!(p.mode, Mode::Naive);
        apply_set(&mut p, "volume=builtin:house256").unwrap();
        assert_eq!(p.volume.as_deref(), Some("builtin:house256"));
        apply_set(&mut p, "volume=64").unwrap();
        assert_eq!(p.volume.as_deref(), Some("64"));
        apply_set(&mut p, "description=2 lights, one = sun").unwrap();
        assert_eq!(p.description.as_deref(), Some("2 lights, one = sun"));
        apply_set(&mut p, "camera.target=[0, 0.5, 0]").unwrap();
        assert_eq!(p.camera.target, Vec3::new(0.0, 0.5, 0.0));
        apply_set(&mut p, "camera={distance = 2}").unwrap();
        assert_eq!(p.camera, Camera { distance: 2.0, ..Camera::default() });
        apply_set(&mut p, "version=1").unwrap();
        // Other values untouched by all of this.
        assert_eq!(p.shadow_steps, 16);
        assert_eq!(p.gamma, 2.2);
    }

    #[test]
    fn apply_set_errors_leave_params_unchanged() {
        let mut p = weird();
        let before = p.clone();
        let cases: &[(&str, &[&str])] = &[
            ("steps", &["--set steps", "key=value"]),
            ("=3", &["empty"]),
            ("camera..yaw_deg=3", &["empty part"]),
            ("stage=shadow", &["stage = \"shadow\"", "box | texture"]),
            ("steps=64.0", &["steps", "integer in 1..=4096"]),
            ("steps=0", &["steps = 0", "1..=4096"]),
            ("density=-1", &["density = -1", ">= 0"]),
            ("density=nan", &["density = nan", "not a finite"]),
            ("camera.distance=0", &["camera.distance = 0", "> 0"]),
            ("camera.fov_y_deg=inf", &["camera.fov_y_deg"]),
            ("camera.roll=1", &["unknown key camera.roll", "camera.yaw_deg"]),
            ("foo=1", &["unknown key foo", "density"]),
            ("foo.bar=1", &["unknown key foo.bar"]),
            ("steps.x=1", &["unknown key steps.x", "no sub-keys"]),
            ("camera.target.x=1", &["unknown key camera.target.x"]),
            ("light_dir=[0, 1", &["light_dir", "array of 3 numbers"]),
            ("light_dir=[0,0,0]", &["light_dir", "non-zero"]),
            ("version=2", &["version = 2"]),
            ("camera=3", &["camera", "table"]),
            ("camera={fov = 3}", &["unknown key camera.fov"]),
            ("description=", &[]),
        ];
        for (a, parts) in cases {
            match apply_set(&mut p, a) {
                Ok(()) => {
                    // Only `description=` (an empty one-liner) is fine.
                    assert_eq!(*a, "description=");
                    p = before.clone();
                }
                Err(e) => {
                    let msg = e.to_string();
                    assert!(!msg.contains('\n'), "{msg}");
                    assert_contains(&msg, parts);
                    assert_bits_eq(&p, &before);
                }
            }
        }
        // `volume=` is an empty volume: an error.
        assert!(apply_set(&mut p, "volume=").is_err());
        assert_bits_eq(&p, &before);
    }

    #[test]
    fn apply_set_keeps_exact_values() {
        let mut p = weird();
        apply_set(&mut p, "steps=7").unwrap();
        let mut w = weird();
        w.steps = 7;
        assert_bits_eq(&p, &w);
    }

    fn toml_files(dir: &Path) -> Vec<PathBuf> {
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        files.sort();
        files
    }

    #[test]
    fn project_presets_parse_and_are_canonical() {
        let dir = crate::repo_path("presets");
        let files = toml_files(&dir);
        assert!(files.len() >= 6, "{files:?}");
        for f in &files {
            let p = load(f).unwrap_or_else(|e| panic!("{e}"));
            // Written as to_toml_string writes them, after a comment header.
            let text = std::fs::read_to_string(f).unwrap();
            let body: String = text.lines().skip_while(|l| l.starts_with('#')).map(|l| format!("{l}\n")).collect();
            assert_eq!(body, to_toml_string(&p), "{} is not in canonical form", f.display());
        }
        assert_eq!(load(&dir.join("default.toml")).unwrap(), RenderParams::default());
        for s in Stage::ALL {
            let p = load(&dir.join(format!("{}-{}.toml", s.number(), s.name()))).unwrap();
            assert_eq!(p.stage, s);
            let desc = p.description.as_deref().unwrap();
            assert!(desc.starts_with(&format!("Stage {}:", s.number())), "{desc}");
            if Stage::COURSE.contains(&s) {
                // The course's stage presets differ from the defaults only in
                // stage, and pick the shadow level from the volume's size.
                assert!(p.shadow_mip_auto, "{s:?}");
                assert_eq!(RenderParams { stage: Stage::Shadows, description: None, shadow_mip_auto: false, ..p }, RenderParams::default());
            } else {
                assert!(p.volume.is_some(), "{s:?}: the preset opens a volume that suits the stage");
            }
        }
    }

    #[test]
    fn conformance_presets_parse() {
        let dir = crate::repo_path("tests/conformance");
        let files = toml_files(&dir);
        assert!(!files.is_empty());
        for f in &files {
            let p = load(f).unwrap_or_else(|e| panic!("{e}"));
            // And they survive a round trip.
            assert_bits_eq(&params(&to_toml_string(&p)), &p);
        }
    }

    /// A value of `row` within its range, from `seed`.
    fn random_value(row: &Param, seed: &mut u64) -> registry::Value {
        use registry::Value;
        *seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        let r = (*seed >> 33) as u32;
        let unit = r as f32 / (1u64 << 31) as f32;
        match row.kind {
            Kind::Int { min, max, one_of, .. } if !one_of.is_empty() => Value::Int(one_of[r as usize % one_of.len()].clamp(min, max)),
            Kind::Int { min, max, .. } => Value::Int(min + (r as u64 % (max as u64 - min as u64 + 1)) as u32),
            Kind::Float { valid, .. } => {
                let top = valid.max.min(1e4);
                let x = valid.min + unit * (top - valid.min);
                Value::Float(if valid.contains(x) { x } else { top })
            }
            Kind::Bool { .. } => Value::Bool(r % 2 == 1),
            Kind::Choice { names, .. } => Value::Choice(r as usize % names.len()),
            Kind::Custom { .. } => unreachable!(),
        }
    }

    fn generic_rows() -> impl Iterator<Item = &'static Param> {
        PARAMS.iter().filter(|r| r.is_generic())
    }

    #[test]
    fn every_registry_row_round_trips_at_random_values() {
        let mut seed = 11;
        for round in 0..200 {
            let mut p = if round % 2 == 0 { RenderParams::default() } else { weird() };
            for row in generic_rows() {
                row.set(&mut p, random_value(row, &mut seed));
            }
            let text = to_toml_string(&p);
            assert_bits_eq(&params(&text), &p);
            for row in generic_rows() {
                assert!(row.get(&params(&text)).unwrap().same(row.get(&p).unwrap()), "{}: {text}", row.key);
            }
        }
    }

    #[test]
    fn every_registry_row_can_be_set() {
        let mut seed = 5;
        for row in generic_rows() {
            for _ in 0..20 {
                let mut p = weird();
                let mut expected = p.clone();
                let v = random_value(row, &mut seed);
                // `--set` sets a key as a user does (the shadow mip turns its auto switch off).
                row.set_by_hand(&mut expected, v);
                let text = row_text(row, &expected);
                apply_set(&mut p, &format!("{}={text}", row.key)).unwrap_or_else(|e| panic!("{}={text}: {e}", row.key));
                assert_bits_eq(&p, &expected);
                // A choice's bare name is taken as a string.
                if let registry::Value::Choice(i) = v {
                    let mut q = weird();
                    apply_set(&mut q, &format!("{}={}", row.key, text.trim_matches('"'))).unwrap();
                    assert!(row.get(&q).unwrap().same(registry::Value::Choice(i)));
                }
            }
        }
    }

    #[test]
    fn every_registry_row_rejects_values_outside_its_range_naming_the_key() {
        for row in generic_rows() {
            let mut bad: Vec<String> = Vec::new();
            match row.kind {
                Kind::Int { min, max, one_of, .. } => {
                    bad.push((max as i64 + 1).to_string());
                    bad.push((min as i64 - 1).to_string());
                    bad.push(format!("{min}.5"));
                    if let Some(v) = (min..=max).find(|v| !one_of.is_empty() && !one_of.contains(v)) {
                        bad.push(v.to_string());
                    }
                }
                Kind::Float { valid, .. } => {
                    bad.push(fmt_f32(valid.max * 2.0));
                    bad.push(fmt_f32(valid.min - 1.0));
                    bad.push("nan".into());
                    bad.push("\"1\"".into());
                }
                Kind::Bool { .. } => bad.extend(["1".to_owned(), "\"true\"".to_owned()]),
                Kind::Choice { .. } => bad.extend(["\"no such name\"".to_owned(), "3".to_owned()]),
                Kind::Custom { .. } => unreachable!(),
            }
            for value in bad {
                let text = match row.table() {
                    Some(table) => format!("[{table}]\n{} = {value}\n", row.name()),
                    None => format!("{} = {value}\n", row.key),
                };
                let e = from_toml_str(&text, Some(Path::new("p.toml"))).expect_err(&text);
                assert_eq!(e.key(), Some(row.key), "{text}: {e}");
                let msg = e.to_string();
                assert!(msg.starts_with("p.toml: ") && msg.contains(row.key) && !msg.contains('\n'), "{msg}");
                let mut p = weird();
                assert!(apply_set(&mut p, &format!("{}={value}", row.key)).is_err(), "--set {}={value}", row.key);
                assert_bits_eq(&p, &weird());
            }
        }
    }

    #[test]
    fn keys_come_from_the_registry() {
        // SPEC's keys in SPEC's order (§4, then §6 and §7's), with the
        // project's keys (written only when they differ from the default)
        // anywhere between them.
        let spec_order = [
            "version",
            "stage",
            "density",
            "steps",
            "shadow_steps",
            "shadow_mip",
            "light_dir",
            "gamma",
            "background",
            "volume",
            "description",
            "mode",
            "shading",
            "iso_value",
            "transfer",
            "lighting",
            "camera",
        ];
        let spec_keys: Vec<&str> = KEYS.iter().copied().filter(|k| spec_order.contains(k)).collect();
        assert_eq!(spec_keys, spec_order);
        for key in KEYS.iter().filter(|k| !spec_order.contains(k)) {
            let row = registry::param(key).unwrap_or_else(|| panic!("{key} has no row"));
            assert_eq!(row.write, registry::Write::UnlessDefault, "{key}: a project key must keep SPEC-only presets SPEC-only");
        }
        assert_eq!(&KEYS[..2], ["version", "stage"]);
        assert_eq!(LIGHTING_KEYS, ["ambient", "diffuse", "specular", "shininess"]);
        assert!(LIGHTING_KEYS.iter().copied().eq(registry::table_rows("lighting").map(Param::name)));
    }
}
