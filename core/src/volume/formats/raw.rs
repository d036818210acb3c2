//! Raw scalar files with dims and type in the name (SPEC §1, §6): `name_64x64x128_int16.raw`,
//! little-endian, no header. Types: uint8, int8, uint16, int16, uint32, int32, float32, float64,
//! and the short names u8, i8, u16, i16, u32, i32, f32, f64. `_rgba8.raw` is `volume::load`'s.

use std::path::Path;

use super::layout::{DataLayout, Stored};
use super::{FormatError, LoadLimits, ScalarField, ScalarType, byte_count, check_dims, file_len, load_plain};

/// The element type named by a file-name token.
pub fn type_from_name(token: &str) -> Option<ScalarType> {
    Some(match token {
        "uint8" | "u8" => ScalarType::U8,
        "int8" | "i8" => ScalarType::I8,
        "uint16" | "u16" => ScalarType::U16,
        "int16" | "i16" => ScalarType::I16,
        "uint32" | "u32" => ScalarType::U32,
        "int32" | "i32" => ScalarType::I32,
        "float32" | "f32" => ScalarType::F32,
        "float64" | "f64" => ScalarType::F64,
        _ => return None,
    })
}

/// Dims (as written, not yet checked) and type from `name_64x64x128_int16.raw`.
pub fn dims_and_type_from_name(file_name: &str) -> Option<([u64; 3], ScalarType)> {
    let stem = file_name.strip_suffix(".raw")?;
    let mut parts = stem.rsplit('_');
    let ty = type_from_name(parts.next()?)?;
    let dims: Vec<u64> = parts.next()?.split('x').map(|d| d.parse().ok()).collect::<Option<_>>()?;
    match dims[..] {
        [x, y, z] => Some(([x, y, z], ty)),
        _ => None,
    }
}

/// The dims of a named raw file checked, and its size against them: its byte count.
fn plan(path: &Path, dims: [u64; 3], ty: ScalarType, limits: &LoadLimits) -> Result<([u32; 3], u64), FormatError> {
    let dims = check_dims(path, dims, limits)?;
    let expected = byte_count(path, dims, ty)?;
    crate::volume::progress::begin("reading", expected);
    let actual = file_len(path)?;
    if actual != expected {
        return Err(FormatError::Size { path: path.to_owned(), actual, expected, what: format!("dims {dims:?} of {ty} in the name") });
    }
    Ok((dims, expected))
}

/// Where a named raw file's values lie (issue 28): all of it, little-endian.
pub fn layout(path: &Path, dims: [u64; 3], ty: ScalarType, limits: &LoadLimits) -> Result<DataLayout, FormatError> {
    let (dims, _) = plan(path, dims, ty, limits)?;
    let stored = Stored::Plain { file: path.to_owned(), offset: 0 };
    Ok(DataLayout {
        header: path.to_owned(),
        dims,
        frames: 1,
        ty,
        big_endian: false,
        slope: 1.0,
        inter: 0.0,
        spacing: [1.0; 3],
        notes: Vec::new(),
        stored,
    })
}

/// Loads a named raw file whose dims and type came from [`dims_and_type_from_name`].
pub fn load(path: &Path, dims: [u64; 3], ty: ScalarType, limits: &LoadLimits) -> Result<ScalarField, FormatError> {
    let (dims, expected) = plan(path, dims, ty, limits)?;
    let values = load_plain(path, path, 0, expected, dims, ty, false, (1.0, 0.0))?;
    Ok(ScalarField { dims, spacing: [1.0; 3], values, frames: 1, stored_type: ty, notes: Vec::new(), extras: Default::default() })
}

#[cfg(test)]
mod tests {
    use super::super::load_scalar;
    use super::super::test_util::{data, err_names, integer_cases};
    use super::*;

    #[test]
    fn names() {
        assert_eq!(dims_and_type_from_name("a_64x64x128_int16.raw"), Some(([64, 64, 128], ScalarType::I16)));
        assert_eq!(dims_and_type_from_name("a_b_2x3x4_f64.raw"), Some(([2, 3, 4], ScalarType::F64)));
        assert_eq!(dims_and_type_from_name("a_2x3x4_rgba8.raw"), None);
        assert_eq!(dims_and_type_from_name("a_2x3_u8.raw"), None);
        assert_eq!(dims_and_type_from_name("a_2x3x4_u8.bin"), None);
        assert_eq!(dims_and_type_from_name("a_99999999999999999999x3x4_u8.raw"), None);
    }

    #[test]
    fn names_in_capitals_open() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("CT_2X3X1_INT16.RAW");
        std::fs::write(&p, [1u8, 0, 2, 0, 3, 0, 4, 0, 5, 0, 6, 0]).unwrap();
        let f = load_scalar(&p, &LoadLimits::default()).unwrap().unwrap();
        assert_eq!((f.dims, f.stored_type), ([2, 3, 1], ScalarType::I16));
        assert_eq!(f.values, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    }

    #[test]
    fn stent_opens() {
        let f = load_scalar(&data("scalar/stent_64x64x128_uint8.raw"), &LoadLimits::default()).unwrap().unwrap();
        assert_eq!(f.dims, [64, 64, 128]);
        assert_eq!(f.spacing, [1.0; 3]);
        assert_eq!(f.stored_type, ScalarType::U8);
        assert_eq!(f.min_max(), (0.0, 250.0));
    }

    /// A file shaped like the cranium CT (`cranium_128x128x108_uint8.raw`,
    /// GPL-2 and so not in the repository), written here.
    #[test]
    fn a_cranium_shaped_file_opens() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cranium_128x128x108_uint8.raw");
        std::fs::write(&path, (0..128 * 128 * 108).map(|i| (i % 251) as u8).collect::<Vec<u8>>()).unwrap();
        let f = load_scalar(&path, &LoadLimits::default()).unwrap().unwrap();
        assert_eq!(f.dims, [128, 128, 108]);
        assert_eq!(f.values.len(), 128 * 128 * 108);
        assert_eq!((f.stored_type, f.min_max()), (ScalarType::U8, (0.0, 250.0)));
    }

    #[test]
    fn types_and_bad_files() {
        let dir = tempfile::tempdir().unwrap();
        let l = LoadLimits::default();
        let p = dir.path().join("t_2x1x1_float64.raw");
        std::fs::write(&p, [1.5f64, -2.0].iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<_>>()).unwrap();
        let f = load_scalar(&p, &l).unwrap().unwrap();
        assert_eq!((f.values.to_vec(), f.stored_type), (vec![1.5, -2.0], ScalarType::F64));
        let p = dir.path().join("t_3x1x1_i16.raw");
        std::fs::write(&p, [1i16, -2, 3].iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<_>>()).unwrap();
        assert_eq!(load_scalar(&p, &l).unwrap().unwrap().values, [1.0, -2.0, 3.0]);
        // Too short, too long.
        let p = dir.path().join("short_2x2x2_uint16.raw");
        std::fs::write(&p, [0u8; 15]).unwrap();
        let msg = err_names(load_scalar(&p, &l).unwrap(), "short_2x2x2_uint16.raw");
        assert!(msg.contains("15 bytes") && msg.contains("16 bytes"), "{msg}");
        let p = dir.path().join("long_2x2x2_uint8.raw");
        std::fs::write(&p, [0u8; 9]).unwrap();
        err_names(load_scalar(&p, &l).unwrap(), "long_2x2x2_uint8.raw");
        // NaN names the voxel.
        let p = dir.path().join("nan_2x1x1_f32.raw");
        std::fs::write(&p, [1.0f32, f32::INFINITY].iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<_>>()).unwrap();
        let msg = err_names(load_scalar(&p, &l).unwrap(), "nan_2x1x1_f32.raw");
        assert!(msg.contains("voxel 1"), "{msg}");
        // Dims over the limits or overflowing, before the file is even opened.
        for name in ["big_4097x1x1_u8.raw", "big_4096x4096x4096_f64.raw", "zero_0x1x1_u8.raw", "huge_18446744073709551615x2x2_u8.raw"] {
            err_names(load_scalar(&dir.path().join(name), &l).unwrap(), name);
        }
        // Missing file.
        err_names(load_scalar(&dir.path().join("gone_1x1x1_u8.raw"), &l).unwrap(), "gone_1x1x1_u8.raw");
    }

    #[test]
    fn int8_int32_and_uint32_values() {
        let dir = tempfile::tempdir().unwrap();
        for (ty, le, _, want) in integer_cases() {
            let p = dir.path().join(format!("v_2x2x2_{}.raw", ty.name()));
            std::fs::write(&p, &le).unwrap();
            let f = load_scalar(&p, &LoadLimits::default()).unwrap().unwrap();
            assert_eq!((f.dims, f.stored_type), ([2, 2, 2], ty));
            assert_eq!(f.values, want, "{ty}");
        }
    }
}
