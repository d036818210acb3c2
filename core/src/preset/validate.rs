//! A TOML table to [`RenderParams`]: every key checked against its registry row
//! or its hand-written rule, one code path for files and `--set`.

use super::*;

/// Validation context: the file and the table prefix ("" or "camera.").
pub(super) struct Ctx<'a> {
    pub(super) path: Option<&'a Path>,
    pub(super) prefix: &'static str,
}

impl Ctx<'_> {
    pub(super) fn path(&self) -> Option<PathBuf> {
        self.path.map(Path::to_path_buf)
    }

    pub(super) fn key(&self, key: &str) -> String {
        format!("{}{}", self.prefix, one_line(key))
    }

    pub(super) fn wrong_type(&self, key: &str, expected: &str, found: &Value) -> PresetError {
        PresetError::WrongType { path: self.path(), key: self.key(key), expected: expected.to_string(), found: describe(found) }
    }

    pub(super) fn out_of_range(&self, key: &str, value: &Value, allowed: impl Into<String>) -> PresetError {
        PresetError::OutOfRange { path: self.path(), key: self.key(key), value: show(value), allowed: allowed.into() }
    }

    pub(super) fn not_finite(&self, key: &str, value: &Value) -> PresetError {
        PresetError::NotFinite { path: self.path(), key: self.key(key), value: show(value) }
    }

    pub(super) fn check_keys(&self, table: &Table, known: &[&str]) -> Result<(), PresetError> {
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
    pub(super) fn number(&self, key: &str, v: &Value, expected: &str) -> Result<f32, PresetError> {
        match v {
            Value::Integer(i) => Ok(*i as f32),
            Value::Float(f) => {
                let x = *f as f32;
                if x.is_finite() { Ok(x) } else { Err(self.not_finite(key, v)) }
            }
            other => Err(self.wrong_type(key, expected, other)),
        }
    }

    pub(super) fn f32_key(&self, t: &Table, key: &str, default: f32, allowed: &str, ok: impl Fn(f32) -> bool) -> Result<f32, PresetError> {
        let Some(v) = t.get(key) else { return Ok(default) };
        let x = self.number(key, v, &format!("a number ({allowed})"))?;
        if ok(x) { Ok(x) } else { Err(self.out_of_range(key, v, format!("{allowed}{}", rounding_note(v)))) }
    }

    pub(super) fn u32_key(&self, t: &Table, key: &str, default: u32, range: std::ops::RangeInclusive<u32>) -> Result<u32, PresetError> {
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

    pub(super) fn vec3_key(
        &self,
        t: &Table,
        key: &str,
        default: Vec3,
        allowed: &str,
        ok: impl Fn(Vec3) -> bool,
    ) -> Result<Vec3, PresetError> {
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
    pub(super) fn numbers<const K: usize>(&self, key: &str, v: &Value, expected: &str) -> Result<[f32; K], PresetError> {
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
    pub(super) fn points<const K: usize>(
        &self,
        t: &Table,
        key: &str,
        default: &[[f32; K]],
        shape: &str,
    ) -> Result<Vec<[f32; K]>, PresetError> {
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

    pub(super) fn str_key<'t>(&self, t: &'t Table, key: &str, expected: &str) -> Result<Option<&'t str>, PresetError> {
        match t.get(key) {
            None => Ok(None),
            Some(Value::String(s)) => Ok(Some(s)),
            Some(other) => Err(self.wrong_type(key, expected, other)),
        }
    }

    /// Reads the registry row `row` from `t` (the row's key inside its table)
    /// into `p`; a missing key leaves `p` as it is.
    pub(super) fn read_row(&self, t: &Table, row: &Param, p: &mut RenderParams) -> Result<(), PresetError> {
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
pub(super) fn from_table(t: &Table, path: Option<&Path>) -> Result<RenderParams, PresetError> {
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
pub(super) fn read_custom(ctx: &Ctx<'_>, t: &Table, key: &str, p: &mut RenderParams) -> Result<(), PresetError> {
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

pub(super) fn transfer_from_table(t: &Table, path: Option<&Path>) -> Result<Transfer, PresetError> {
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

pub(super) fn camera_from_table(t: &Table, path: Option<&Path>) -> Result<Camera, PresetError> {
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
pub(super) fn rounding_note(v: &Value) -> &'static str {
    let vanishes = |v: &Value| matches!(v, Value::Float(f) if *f != 0.0 && *f as f32 == 0.0);
    let any = match v {
        Value::Array(items) => items.iter().any(vanishes),
        v => vanishes(v),
    };
    if any { " (numbers are held as 32-bit floats, and a non-zero number below about 1e-45 in size rounds to 0)" } else { "" }
}

/// "float 64.0", "string \"x\"", ... for wrong-type messages.
pub(super) fn describe(v: &Value) -> String {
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
pub(super) fn show(v: &Value) -> String {
    let mut s = String::new();
    show_into(&mut s, v);
    if s.chars().count() > 80 {
        s = s.chars().take(77).collect::<String>() + "...";
    }
    s
}

pub(super) fn show_into(out: &mut String, v: &Value) {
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

pub(super) fn fmt_f64(f: f64) -> String {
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
