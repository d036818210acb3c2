//! The CLI's `--set key=value` (SPEC §5): the parameters as a table, one key
//! replaced, and the whole table validated again.

use super::*;

/// `p` as a TOML table with every key (f32s widened exactly).
pub(super) fn to_table(p: &RenderParams) -> Table {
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
