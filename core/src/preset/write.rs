//! [`RenderParams`] to preset text that reads back bit for bit, and the atomic save.

use super::*;

/// An f32 as a TOML float: the shortest decimal that reads back to the same f32,
/// always with a fraction or an exponent (`16.0`, `-0.0`, `1e-7`).
pub(super) fn fmt_f32(x: f32) -> String {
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

pub(super) fn fmt_points<const K: usize>(points: &[[f32; K]]) -> String {
    let items: Vec<String> = points.iter().map(|p| format!("[{}]", p.iter().map(|&c| fmt_f32(c)).collect::<Vec<_>>().join(", "))).collect();
    format!("[{}]", items.join(", "))
}

/// A TF point list as a TOML array of arrays (f32s widened exactly).
pub(super) fn points_value<const K: usize>(points: &[[f32; K]]) -> Value {
    Value::Array(points.iter().map(|p| Value::Array(p.iter().map(|&c| Value::Float(c as f64)).collect())).collect())
}

pub(super) fn fmt_vec3(v: Vec3) -> String {
    format!("[{}, {}, {}]", fmt_f32(v.x), fmt_f32(v.y), fmt_f32(v.z))
}

/// A TOML basic string.
pub(super) fn quote(s: &str) -> String {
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
pub(super) fn row_text(row: &Param, p: &RenderParams) -> String {
    match row.kind {
        Kind::Int { get, .. } => get(p).to_string(),
        Kind::Float { get, .. } => fmt_f32(get(p)),
        Kind::Bool { get, .. } => get(p).to_string(),
        Kind::Choice { names, get, .. } => quote(names[get(p)]),
        Kind::Custom { .. } => unreachable!("{} is written by hand", row.key),
    }
}

/// A generic row's value as a TOML value (f32s widened exactly).
pub(super) fn row_value(row: &Param, p: &RenderParams) -> Value {
    match row.kind {
        Kind::Int { get, .. } => Value::Integer(get(p).into()),
        Kind::Float { get, .. } => Value::Float(get(p) as f64),
        Kind::Bool { get, .. } => Value::Boolean(get(p)),
        Kind::Choice { names, get, .. } => Value::String(names[get(p)].into()),
        Kind::Custom { .. } => unreachable!("{} is written by hand", row.key),
    }
}

/// Writes a key that the registry does not drive ([`Kind::Custom`]).
pub(super) fn write_custom(s: &mut String, key: &str, p: &RenderParams) {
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
