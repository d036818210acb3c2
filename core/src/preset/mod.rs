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
//!
//! The files: `parse` (text to a TOML table), `validate` (a table to
//! parameters), `write` (parameters to text, and the atomic save), `set` (`--set`),
//! `cut` (SPEC §8's keys) and `error` ([`PresetError`]).

mod cut;
mod error;
mod parse;
mod set;
mod validate;
mod write;

#[cfg(test)]
mod tests;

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

pub use error::PresetError;
pub use parse::{from_toml_str, load};
pub use set::apply_set;
use validate::*;
use write::*;
pub use write::{save, to_toml_string};
