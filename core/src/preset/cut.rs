//! The SPEC §8 keys of a preset: `label_volume`, `[crop]`, `[[clip]]` and
//! `[labels]` (with the project's `names`), read, written and turned into
//! the table `--set` edits. `time` and `transfer.gradient_opacity` are read
//! with the registry's rows and the TF.

use std::fmt::Write as _;

use glam::Vec3;
use toml::{Table, Value};

use super::{Ctx, PresetError, fmt_f32, fmt_vec3, quote};
use crate::cut::labels::MAX_LABEL;
use crate::cut::{ClipPlane, Crop, Labels, MAX_CLIP_PLANES};
use crate::params::RenderParams;

pub const CROP_KEYS: [&str; 2] = ["min", "max"];
pub const CLIP_KEYS: [&str; 2] = ["normal", "offset"];
pub const LABELS_KEYS: [&str; 6] = ["mix", "only", "hidden", "colors", "opacity", "names"];

/// Reads `[crop]`.
pub(super) fn read_crop(ctx: &Ctx<'_>, v: &Value) -> Result<Crop, PresetError> {
    let Value::Table(t) = v else { return Err(ctx.wrong_type("crop", "a table ([crop] with min and max)", v)) };
    let ctx = Ctx { path: ctx.path, prefix: "crop." };
    ctx.check_keys(t, &CROP_KEYS)?;
    let d = Crop::default();
    let unit = |v: Vec3| v.to_array().iter().all(|c| (0.0..=1.0).contains(c));
    let min = ctx.vec3_key(t, "min", d.min, "texture coordinates, each in [0, 1]", unit)?;
    let max = ctx.vec3_key(t, "max", d.max, "texture coordinates, each in [0, 1]", unit)?;
    if let Some(problem) = Crop::problem(min, max) {
        let (key, value) = if t.contains_key("max") { ("max", &t["max"]) } else { ("min", &t["min"]) };
        return Err(ctx.out_of_range(key, value, format!("{problem} (min = {}, max = {})", fmt_vec3(min), fmt_vec3(max))));
    }
    Ok(Crop { min, max })
}

/// Reads `[[clip]]`: an array of at most six tables.
pub(super) fn read_clip(ctx: &Ctx<'_>, v: &Value) -> Result<Vec<ClipPlane>, PresetError> {
    let expected = "an array of tables ([[clip]] with normal and offset)";
    let Value::Array(items) = v else { return Err(ctx.wrong_type("clip", expected, v)) };
    if items.len() > MAX_CLIP_PLANES {
        return Err(ctx.out_of_range("clip", v, format!("at most {MAX_CLIP_PLANES} planes (found {})", items.len())));
    }
    let mut planes = Vec::with_capacity(items.len());
    for (i, item) in items.iter().enumerate() {
        let key = format!("clip[{i}]");
        let Value::Table(t) = item else { return Err(ctx.wrong_type(&key, "a table with normal and offset", item)) };
        if let Some(k) = t.keys().find(|k| !CLIP_KEYS.contains(&k.as_str())) {
            return Err(PresetError::UnknownKey {
                path: ctx.path(),
                key: format!("{key}.{k}"),
                allowed: format!("{key}.normal, {key}.offset"),
            });
        }
        let normal_key = format!("{key}.normal");
        let Some(normal) = t.get("normal") else {
            return Err(ctx.wrong_type(&normal_key, "an array of 3 numbers (a non-zero normal); it is required", &Value::Table(t.clone())));
        };
        let mut wrapper = Table::new();
        wrapper.insert(normal_key.clone(), normal.clone());
        let nonzero = |v: Vec3| v.as_dvec3().try_normalize().is_some();
        let normal = ctx.vec3_key(&wrapper, &normal_key, Vec3::X, "finite, with a non-zero length", nonzero)?;
        let offset = match t.get("offset") {
            None => 0.0,
            Some(o) => ctx.number(&format!("{key}.offset"), o, "a number (world units)")?,
        };
        planes.push(ClipPlane { normal, offset });
    }
    Ok(planes)
}

/// A label value >= 1 (`what` names the list entry for messages).
fn label_number(ctx: &Ctx<'_>, key: &str, v: &Value) -> Result<u32, PresetError> {
    let allowed = format!("a label, an integer in 1..={MAX_LABEL}");
    match v {
        Value::Integer(i) => match u32::try_from(*i) {
            Ok(n) if (1..=MAX_LABEL).contains(&n) => Ok(n),
            _ => Err(ctx.out_of_range(key, v, allowed)),
        },
        other => Err(ctx.wrong_type(key, &allowed, other)),
    }
}

/// The entries of a `[[label, ...], ...]` list, each label given once.
fn label_entries<'v>(ctx: &Ctx<'_>, t: &'v Table, key: &str, shape: &str) -> Result<Vec<(u32, &'v [Value])>, PresetError> {
    let Some(v) = t.get(key) else { return Ok(Vec::new()) };
    let expected = format!("an array of {shape} entries");
    let Value::Array(items) = v else { return Err(ctx.wrong_type(key, &expected, v)) };
    let mut out: Vec<(u32, &[Value])> = Vec::with_capacity(items.len());
    for (i, item) in items.iter().enumerate() {
        let entry_key = format!("{key}[{i}]");
        let Value::Array(parts) = item else { return Err(ctx.wrong_type(&entry_key, &format!("an entry {shape}"), item)) };
        let Some((first, rest)) = parts.split_first() else { return Err(ctx.wrong_type(&entry_key, &format!("an entry {shape}"), item)) };
        let label = label_number(ctx, &entry_key, first)?;
        if out.iter().any(|(l, _)| *l == label) {
            return Err(ctx.out_of_range(&entry_key, item, format!("each label once (label {label} is given twice)")));
        }
        out.push((label, rest));
    }
    Ok(out)
}

/// Reads `[labels]`.
pub(super) fn read_labels(ctx: &Ctx<'_>, v: &Value) -> Result<Labels, PresetError> {
    let Value::Table(t) = v else { return Err(ctx.wrong_type("labels", "a table ([labels])", v)) };
    let ctx = Ctx { path: ctx.path, prefix: "labels." };
    ctx.check_keys(t, &LABELS_KEYS)?;
    let d = Labels::default();
    let mix = ctx.f32_key(t, "mix", d.mix, "in [0, 1]", |x| (0.0..=1.0).contains(&x))?;
    let only = match t.get("only") {
        None => d.only,
        Some(Value::Boolean(b)) => *b,
        Some(other) => return Err(ctx.wrong_type("only", "a boolean (true or false)", other)),
    };
    let hidden = match t.get("hidden") {
        None => Vec::new(),
        Some(Value::Array(items)) => {
            let mut hidden = Vec::with_capacity(items.len());
            for (i, item) in items.iter().enumerate() {
                let l = label_number(&ctx, &format!("hidden[{i}]"), item)?;
                if !hidden.contains(&l) {
                    hidden.push(l);
                }
            }
            hidden
        }
        Some(other) => return Err(ctx.wrong_type("hidden", "an array of labels (integers >= 1)", other)),
    };
    let mut colors = Vec::new();
    for (i, (label, rest)) in label_entries(&ctx, t, "colors", "[label, r, g, b]")?.into_iter().enumerate() {
        let key = format!("colors[{i}]");
        let rgb = ctx.numbers::<3>(&key, &Value::Array(rest.to_vec()), "an entry [label, r, g, b]")?;
        if rgb.iter().any(|c| !(0.0..=1.0).contains(c)) {
            return Err(ctx.out_of_range(&key, &t["colors"][i], "r, g and b each in [0, 1]"));
        }
        colors.push((label, rgb));
    }
    let mut opacity = Vec::new();
    for (i, (label, rest)) in label_entries(&ctx, t, "opacity", "[label, factor]")?.into_iter().enumerate() {
        let key = format!("opacity[{i}]");
        let [factor] = ctx.numbers::<1>(&key, &Value::Array(rest.to_vec()), "an entry [label, factor]")?;
        if !(0.0..=1.0).contains(&factor) {
            return Err(ctx.out_of_range(&key, &t["opacity"][i], "a factor in [0, 1]"));
        }
        opacity.push((label, factor));
    }
    let mut names = Vec::new();
    for (i, (label, rest)) in label_entries(&ctx, t, "names", "[label, \"name\"]")?.into_iter().enumerate() {
        let key = format!("names[{i}]");
        match rest {
            [Value::String(name)] if !name.contains(['\n', '\r']) => names.push((label, name.clone())),
            _ => return Err(ctx.wrong_type(&key, "an entry [label, \"name\"] (one line)", &t["names"][i])),
        }
    }
    Ok(Labels { mix, only, hidden, colors, opacity, names })
}

/// Writes `label_volume`, `[crop]`, `[[clip]]` and `[labels]`, each only when
/// it is not its default (a preset without them stays a SPEC §4 preset).
pub(super) fn write(s: &mut String, key: &str, p: &RenderParams) {
    match key {
        "label_volume" => {
            if let Some(path) = &p.label_volume {
                let _ = writeln!(s, "label_volume = {}", quote(path));
            }
        }
        "crop" => {
            if !p.crop.is_whole() {
                let _ = writeln!(s, "\n[crop]\nmin = {}\nmax = {}", fmt_vec3(p.crop.min), fmt_vec3(p.crop.max));
            }
        }
        "clip" => {
            for plane in &p.clip {
                let _ = writeln!(s, "\n[[clip]]\nnormal = {}\noffset = {}", fmt_vec3(plane.normal), fmt_f32(plane.offset));
            }
        }
        "labels" => {
            let l = &p.labels;
            if *l == Labels::default() {
                return;
            }
            let _ = writeln!(s, "\n[labels]\nmix = {}\nonly = {}", fmt_f32(l.mix), l.only);
            let list = |items: Vec<String>| format!("[{}]", items.join(", "));
            let _ = writeln!(s, "hidden = {}", list(l.hidden.iter().map(u32::to_string).collect()));
            let colors = l.colors.iter().map(|(k, c)| format!("[{k}, {}, {}, {}]", fmt_f32(c[0]), fmt_f32(c[1]), fmt_f32(c[2])));
            let _ = writeln!(s, "colors = {}", list(colors.collect()));
            let _ = writeln!(s, "opacity = {}", list(l.opacity.iter().map(|(k, f)| format!("[{k}, {}]", fmt_f32(*f))).collect()));
            if !l.names.is_empty() {
                let _ = writeln!(s, "names = {}", list(l.names.iter().map(|(k, n)| format!("[{k}, {}]", quote(n))).collect()));
            }
        }
        other => unreachable!("{other} is no SPEC §8 key"),
    }
}

/// The TOML value of a SPEC §8 key for `--set` (`None`: leave it out).
pub(super) fn value(key: &str, p: &RenderParams) -> Option<Value> {
    let f = |x: f32| Value::Float(x as f64);
    let v3 = |v: Vec3| Value::Array(v.to_array().iter().map(|&c| f(c)).collect());
    let int = |l: u32| Value::Integer(l.into());
    Some(match key {
        "label_volume" => Value::String(p.label_volume.clone()?),
        "crop" => Value::Table(Table::from_iter([("min".to_owned(), v3(p.crop.min)), ("max".to_owned(), v3(p.crop.max))])),
        "clip" => Value::Array(
            p.clip
                .iter()
                .map(|c| Value::Table(Table::from_iter([("normal".to_owned(), v3(c.normal)), ("offset".to_owned(), f(c.offset))])))
                .collect(),
        ),
        "labels" => {
            let l = &p.labels;
            let mut t = Table::new();
            t.insert("mix".into(), f(l.mix));
            t.insert("only".into(), Value::Boolean(l.only));
            t.insert("hidden".into(), Value::Array(l.hidden.iter().map(|&k| int(k)).collect()));
            let colors = l.colors.iter().map(|(k, c)| Value::Array(vec![int(*k), f(c[0]), f(c[1]), f(c[2])]));
            t.insert("colors".into(), Value::Array(colors.collect()));
            t.insert("opacity".into(), Value::Array(l.opacity.iter().map(|(k, x)| Value::Array(vec![int(*k), f(*x)])).collect()));
            let names = l.names.iter().map(|(k, n)| Value::Array(vec![int(*k), Value::String(n.clone())]));
            t.insert("names".into(), Value::Array(names.collect()));
            Value::Table(t)
        }
        other => unreachable!("{other} is no SPEC §8 key"),
    })
}
