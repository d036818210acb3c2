//! Volume sources: course raw cubes (N inferred from the size) and RGBA raw
//! files with their dims in the name (SPEC §1), the scalar formats of SPEC §6
//! ([`super::formats`]), and the procedural `builtin:house<N>` and
//! `builtin:phantom<N>`.

use std::io::Read;
use std::path::{Path, PathBuf};

use super::{Volume, Voxel, house};

use super::formats::{LoadLimits, ScalarField, check_dims, load_scalar, load_scalar_channel, shown_path};
use super::house::MAX_BUILTIN_N;

#[derive(thiserror::Error, Debug)]
pub enum VolumeError {
    #[error("{}: {source}", shown_path(path))]
    Io { path: PathBuf, source: std::io::Error },
    #[error(
        "{}: {size} bytes is not a course raw cube; expected N*N*N*4 bytes ({expected}), or dims in the name like name_64x64x128_rgba8.raw",
        shown_path(path)
    )]
    NotACube { path: PathBuf, size: u64, expected: String },
    #[error("{}: {size} bytes does not match the dims in its name {dims:?} ({kind}): expected {expected} bytes", shown_path(path))]
    SizeMismatch { path: PathBuf, size: u64, dims: [u32; 3], kind: &'static str, expected: u64 },
    #[error(
        "{name}: not a built-in volume; use builtin:house<N> (RGBA) with N in 1..={MAX_BUILTIN_N}, e.g. builtin:house256, or builtin:phantom<N> (scalar)"
    )]
    UnknownBuiltin { name: String },
    #[error(transparent)]
    Format(#[from] super::formats::FormatError),
    #[error("{}: dims {dims:?} in the name are not valid (each must be >= 1)", shown_path(path))]
    BadDims { path: PathBuf, dims: [u32; 3] },
}

/// Voxel type named in a raw file name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RawKind {
    /// 4 bytes a voxel, straight RGBA.
    Rgba8,
    /// 1 byte a voxel, a scalar data value (SPEC §6).
    Uint8,
}

impl RawKind {
    fn bytes_per_voxel(self) -> u64 {
        match self {
            RawKind::Rgba8 => 4,
            RawKind::Uint8 => 1,
        }
    }
    fn name(self) -> &'static str {
        match self {
            RawKind::Rgba8 => "rgba8",
            RawKind::Uint8 => "uint8",
        }
    }
}

/// Loads `spec`: `builtin:house<N>`, a file or folder path, or an OME-Zarr store's URL.
pub fn load(spec: &str) -> Result<Volume, VolumeError> {
    load_channel(spec, None)
}

/// [`load`], with one channel of an OME-Zarr store's c axis (0 when `None`; any other volume
/// refuses a channel).
pub fn load_channel(spec: &str, channel: Option<u32>) -> Result<Volume, VolumeError> {
    if channel.is_some() {
        let field = load_scalar_channel(Path::new(spec), &LoadLimits::default(), channel).expect("a channel is always answered");
        return Ok(from_field(field?, spec));
    }
    if spec.starts_with("builtin:phantom") {
        return Ok(from_field(load_scalar(Path::new(spec), &LoadLimits::default()).expect("a phantom spec")?, spec));
    }
    if spec.starts_with("builtin:") {
        return match house::parse_builtin(spec) {
            Some(n) => Ok(house::house(n)),
            None => Err(VolumeError::UnknownBuiltin { name: spec.to_owned() }),
        };
    }
    load_file(Path::new(spec))
}

/// Loads a raw file: dims from the name when it has them, else a course cube.
pub fn load_file(path: &Path) -> Result<Volume, VolumeError> {
    if let Some(field) = load_scalar(path, &LoadLimits::default()) {
        return Ok(from_field(field?, &path.display().to_string()));
    }
    let io = |source| VolumeError::Io { path: path.to_owned(), source };
    // Every size is checked (against the file's real size and the load limits) before the file is read.
    let limits = LoadLimits::default();
    let size = std::fs::metadata(path).map_err(io)?.len();
    let source = path.display().to_string();
    let file_name = path.file_name().map(|n| n.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    if let Some((dims, kind)) = dims_from_name(&file_name) {
        if dims.contains(&0) {
            return Err(VolumeError::BadDims { path: path.to_owned(), dims });
        }
        // Checked: dims like 4294967295x4294967295x2 overflow a 64-bit byte count.
        let expected = dims.iter().fold(kind.bytes_per_voxel() as u128, |a, &d| a * d as u128);
        if size as u128 != expected {
            let expected = u64::try_from(expected).unwrap_or(u64::MAX);
            return Err(VolumeError::SizeMismatch { path: path.to_owned(), size, dims, kind: kind.name(), expected });
        }
        check_dims(path, dims.map(u64::from), &limits)?;
        let bytes = read_counted(path, size)?;
        if bytes.len() as u64 != size {
            return Err(VolumeError::SizeMismatch {
                path: path.to_owned(),
                size: bytes.len() as u64,
                dims,
                kind: kind.name(),
                expected: size,
            });
        }
        return Ok(match kind {
            RawKind::Rgba8 => Volume::new(dims, bytes_to_voxels(&bytes), source),
            RawKind::Uint8 => Volume::scalar(dims, bytes.iter().map(|&v| v as f32).collect(), source),
        });
    }
    match cube_side(size) {
        Some(n) => {
            check_dims(path, [n as u64; 3], &limits)?;
            let bytes = read_counted(path, size)?;
            if bytes.len() as u64 != size {
                return Err(VolumeError::NotACube { path: path.to_owned(), size: bytes.len() as u64, expected: nearby_cubes(size) });
            }
            Ok(Volume::new([n; 3], bytes_to_voxels(&bytes), source))
        }
        None => Err(VolumeError::NotACube { path: path.to_owned(), size, expected: nearby_cubes(size) }),
    }
}

/// The whole file (`size` bytes by its metadata), read in chunks that count
/// into the load's progress and stop when it is cancelled.
fn read_counted(path: &Path, size: u64) -> Result<Vec<u8>, VolumeError> {
    crate::volume::progress::begin("reading", size);
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| crate::volume::progress::ProgressRead::new(f).take(size + 1).read_to_end(&mut bytes))
        .map_err(|source| VolumeError::Io { path: path.to_owned(), source })?;
    Ok(bytes)
}

/// A loaded scalar field as a volume (spacing, notes and display hints kept); a 4D field becomes a
/// series of frames (SPEC §8 `time`), a colour image (DICOM RGB) an RGBA volume.
fn from_field(field: ScalarField, source: &str) -> Volume {
    let per_frame: usize = field.dims.iter().map(|&d| d as usize).product();
    let mut volume = if let Some(rgba) = field.extras.rgba {
        Volume::new(field.dims, rgba, source)
    } else if field.frames > 1 {
        let frames = field.values.as_ref().chunks(per_frame).map(crate::volume::ValuesRef::to_vec).collect();
        Volume::series(field.dims, frames, source)
    } else {
        Volume::scalar_values(field.dims, field.values, source)
    };
    volume.spacing = glam::Vec3::from_array(field.spacing);
    volume.notes = field.notes;
    volume.display = field.extras.display;
    volume.orientation = field.extras.orientation;
    volume.dicom_series = field.extras.dicom_series;
    volume
}

fn bytes_to_voxels(bytes: &[u8]) -> Vec<Voxel> {
    bytes.chunks_exact(4).map(|c| [c[0], c[1], c[2], c[3]]).collect()
}

/// `Some(N)` when `size == N^3 * 4` for some N >= 1.
fn cube_side(size: u64) -> Option<u32> {
    if size == 0 || !size.is_multiple_of(4) {
        return None;
    }
    let voxels = size / 4;
    let mut n = (voxels as f64).cbrt().round() as u64;
    while n * n * n > voxels {
        n -= 1;
    }
    while (n + 1).pow(3) <= voxels {
        n += 1;
    }
    (n * n * n == voxels && n <= u32::MAX as u64).then_some(n as u32)
}

/// The course cube sizes around `size`, for the error message.
fn nearby_cubes(size: u64) -> String {
    let n = ((size as f64 / 4.0).cbrt().floor() as u64).max(1);
    let mut sides: Vec<u64> = vec![64, 128, 256];
    sides.extend([n, n + 1]);
    sides.sort_unstable();
    sides.dedup();
    sides.iter().map(|&s| format!("{s}^3 = {} bytes", s as u128 * s as u128 * s as u128 * 4)).collect::<Vec<_>>().join(", ")
}

/// Dims and voxel type from a name like `name_64x64x128_uint8.raw`.
pub fn dims_from_name(file_name: &str) -> Option<([u32; 3], RawKind)> {
    let stem = file_name.strip_suffix(".raw").unwrap_or(file_name);
    let mut parts = stem.rsplit('_');
    let kind = match parts.next()? {
        "rgba8" => RawKind::Rgba8,
        "uint8" => RawKind::Uint8,
        _ => return None,
    };
    let dims_text = parts.next()?;
    let dims: Vec<u32> = dims_text.split('x').map(|d| d.parse().ok()).collect::<Option<_>>()?;
    match dims[..] {
        [x, y, z] => Some(([x, y, z], kind)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, bytes: usize) -> PathBuf {
        let path = dir.join(name);
        std::fs::write(&path, (0..bytes).map(|i| (i % 256) as u8).collect::<Vec<_>>()).unwrap();
        path
    }

    #[test]
    fn course_cube_size_is_inferred() {
        let dir = tempfile::tempdir().unwrap();
        let v = load_file(&write(dir.path(), "cube", 12 * 12 * 12 * 4)).unwrap();
        assert_eq!(v.dims, [12, 12, 12]);
        assert_eq!(v.rgba().unwrap()[1], [4, 5, 6, 7]);
        assert_eq!(cube_side(64 * 64 * 64 * 4), Some(64));
        assert_eq!(cube_side(4), Some(1));
        assert_eq!(cube_side(64 * 64 * 64 * 4 + 4), None);
    }

    #[test]
    fn wrong_size_names_file_size_and_expected_sizes() {
        let dir = tempfile::tempdir().unwrap();
        let path = write(dir.path(), "house64", 1_048_000);
        let msg = load_file(&path).unwrap_err().to_string();
        assert!(msg.contains("house64"), "{msg}");
        assert!(msg.contains("1048000 bytes"), "{msg}");
        assert!(msg.contains("64^3 = 1048576 bytes"), "{msg}");
        assert!(!msg.contains('\n'));
    }

    #[test]
    fn dims_in_the_name() {
        assert_eq!(dims_from_name("stent_64x64x128_uint8.raw"), Some(([64, 64, 128], RawKind::Uint8)));
        assert_eq!(dims_from_name("a_b_3x4x5_rgba8.raw"), Some(([3, 4, 5], RawKind::Rgba8)));
        assert_eq!(dims_from_name("house64"), None);
        assert_eq!(dims_from_name("x_3x4_rgba8.raw"), None);
        let dir = tempfile::tempdir().unwrap();
        let v = load_file(&write(dir.path(), "t_3x4x5_rgba8.raw", 3 * 4 * 5 * 4)).unwrap();
        assert_eq!(v.dims, [3, 4, 5]);
        let g = load_file(&write(dir.path(), "s_2x2x3_uint8.raw", 12)).unwrap();
        assert_eq!(g.scalar_data().unwrap().values.get(5), 5.0);
        assert_eq!(g.data_range(), Some([0.0, 11.0]));
        let msg = load_file(&write(dir.path(), "t_3x4x5_rgba8.raw", 100)).unwrap_err().to_string();
        assert!(msg.contains("t_3x4x5_rgba8.raw") && msg.contains("240 bytes") && msg.contains("100 bytes"), "{msg}");
        let msg = load_file(&write(dir.path(), "z_0x4x5_rgba8.raw", 0)).unwrap_err().to_string();
        assert!(msg.contains("z_0x4x5_rgba8.raw"), "{msg}");
    }

    #[test]
    fn missing_file_and_bad_builtin() {
        let msg = load("/no/such/volume.raw").unwrap_err().to_string();
        assert!(msg.starts_with("/no/such/volume.raw:"), "{msg}");
        for bad in ["builtin:castle", "builtin:house0", "builtin:house", "builtin:house99999"] {
            let msg = load(bad).unwrap_err().to_string();
            assert!(msg.contains(bad) && msg.contains("builtin:house<N>"), "{msg}");
        }
        assert_eq!(load("builtin:house8").unwrap().dims, [8, 8, 8]);
    }
}
