//! The JSON of an OME-Zarr store, read here (not by zarrs) so that every refusal names the file
//! and the key: the group's `multiscales` (axes, datasets and their scales) and, per level, the
//! array's shape, chunk shape, data type and codecs.

use serde_json::Value;

use super::super::ScalarType;

/// Which Zarr format the store is written in (OME-Zarr 0.4 is Zarr v2, 0.5 is Zarr v3).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ZarrFormat {
    V2,
    V3,
}

impl ZarrFormat {
    /// The file holding an array's metadata.
    pub fn array_file(self) -> &'static str {
        match self {
            ZarrFormat::V2 => ".zarray",
            ZarrFormat::V3 => "zarr.json",
        }
    }

    /// How reports name the format.
    pub fn name(self) -> &'static str {
        match self {
            ZarrFormat::V2 => "OME-Zarr 0.4 (Zarr v2)",
            ZarrFormat::V3 => "OME-Zarr 0.5 (Zarr v3)",
        }
    }
}

/// A refusal: the message, which the caller prefixes with the file it came from.
pub type MetaResult<T> = Result<T, String>;

/// Where each OME axis sits among the array's dimensions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AxisLayout {
    pub ndim: usize,
    pub t: Option<usize>,
    pub c: Option<usize>,
    /// The dimensions of x, y and z, in volwb's order (x first).
    pub xyz: [usize; 3],
}

impl AxisLayout {
    /// The length along t, or 1 without a t axis.
    pub fn frames_of(&self, shape: &[u64]) -> u64 {
        self.t.map_or(1, |t| shape[t])
    }

    /// The length along c, or 1 without a c axis.
    pub fn channels_of(&self, shape: &[u64]) -> u64 {
        self.c.map_or(1, |c| shape[c])
    }

    /// x, y, z of an array-ordered list (a shape, a chunk shape, a scale).
    pub fn spatial<T: Copy>(&self, per_dim: &[T]) -> [T; 3] {
        self.xyz.map(|d| per_dim[d])
    }
}

/// One level of the pyramid as `multiscales[0].datasets[i]` gives it.
#[derive(Clone, Debug, PartialEq)]
pub struct DatasetEntry {
    pub path: String,
    /// The scale of each array dimension (the global scale, if any, already applied).
    pub scale: Vec<f64>,
}

/// The facts of one level's array metadata that volwb uses.
#[derive(Clone, Debug, PartialEq)]
pub struct ArrayFacts {
    pub shape: Vec<u64>,
    pub chunks: Vec<u64>,
    pub stored_type: ScalarType,
}

/// The group's OME attributes: `attributes.ome` of a v3 `zarr.json`, or the whole v2 `.zattrs`.
pub fn ome_attributes(format: ZarrFormat, group: &Value) -> MetaResult<&Value> {
    match format {
        ZarrFormat::V2 => Ok(group),
        ZarrFormat::V3 => {
            if group.get("node_type").and_then(Value::as_str) == Some("array") {
                return Err("is a Zarr array, not an OME-Zarr image group; open the folder above it".into());
            }
            group.get("attributes").and_then(|a| a.get("ome")).ok_or_else(|| "no attributes.ome: not an OME-Zarr 0.5 image".to_string())
        }
    }
}

/// `multiscales[0]` of the OME attributes.
pub fn first_multiscale(ome: &Value) -> MetaResult<&Value> {
    match ome.get("multiscales").and_then(Value::as_array) {
        Some(list) if !list.is_empty() => Ok(&list[0]),
        Some(_) => Err("multiscales is an empty list".into()),
        None => Err("no multiscales list: not an OME-Zarr image".into()),
    }
}

/// The axes of `multiscales[0].axes`: names (0.3 strings or 0.4+ objects) placed as t, c, z, y, x.
pub fn parse_axes(multiscale: &Value) -> MetaResult<AxisLayout> {
    const KEY: &str = "multiscales[0].axes";
    let list = multiscale.get("axes").and_then(Value::as_array).ok_or_else(|| format!("{KEY} is missing or not a list"))?;
    let names: Vec<String> = list
        .iter()
        .map(|axis| axis.as_str().or_else(|| axis.get("name").and_then(Value::as_str)).map(str::to_ascii_lowercase))
        .collect::<Option<_>>()
        .ok_or_else(|| format!("{KEY}: every axis needs a name"))?;
    let find = |name: &str| -> MetaResult<Option<usize>> {
        let at: Vec<usize> = names.iter().enumerate().filter(|(_, n)| *n == name).map(|(i, _)| i).collect();
        match at[..] {
            [] => Ok(None),
            [i] => Ok(Some(i)),
            _ => Err(format!("{KEY} name {name} more than once")),
        }
    };
    if let Some(other) = names.iter().find(|n| !["t", "c", "z", "y", "x"].contains(&n.as_str())) {
        return Err(format!("{KEY}: axis {other} is not one of t, c, z, y, x"));
    }
    let (x, y, z) = (find("x")?, find("y")?, find("z")?);
    let (Some(x), Some(y), Some(z)) = (x, y, z) else {
        return Err(format!("{KEY} are [{}]: volwb needs z, y and x (a 2D image is not a volume)", names.join(", ")));
    };
    Ok(AxisLayout { ndim: names.len(), t: find("t")?, c: find("c")?, xyz: [x, y, z] })
}

/// The levels of `multiscales[0].datasets`, each with its scale times the global one.
pub fn parse_datasets(multiscale: &Value, ndim: usize) -> MetaResult<Vec<DatasetEntry>> {
    let global = match multiscale.get("coordinateTransformations") {
        Some(list) => scale_of(list, ndim, "multiscales[0].coordinateTransformations")?,
        None => vec![1.0; ndim],
    };
    let list = multiscale
        .get("datasets")
        .and_then(Value::as_array)
        .filter(|l| !l.is_empty())
        .ok_or("multiscales[0].datasets is missing or empty")?;
    list.iter()
        .enumerate()
        .map(|(i, dataset)| {
            let key = format!("multiscales[0].datasets[{i}]");
            let path = dataset.get("path").and_then(Value::as_str).ok_or_else(|| format!("{key}.path is missing"))?;
            if path.is_empty() || path.split('/').any(|part| part.is_empty() || part == "." || part == "..") {
                return Err(format!("{key}.path {path:?} is not a path inside the store"));
            }
            let transforms =
                dataset.get("coordinateTransformations").ok_or_else(|| format!("{key}.coordinateTransformations is missing"))?;
            let scale = scale_of(transforms, ndim, &format!("{key}.coordinateTransformations"))?;
            Ok(DatasetEntry { path: path.to_owned(), scale: scale.iter().zip(&global).map(|(a, b)| a * b).collect() })
        })
        .collect()
}

/// The `scale` of a coordinateTransformations list (a translation is allowed and not used).
fn scale_of(transforms: &Value, ndim: usize, key: &str) -> MetaResult<Vec<f64>> {
    let list = transforms.as_array().ok_or_else(|| format!("{key} is not a list"))?;
    let scale =
        list.iter().find(|t| t.get("type").and_then(Value::as_str) == Some("scale")).ok_or_else(|| format!("{key} has no scale"))?;
    let values: Vec<f64> = scale
        .get("scale")
        .and_then(Value::as_array)
        .and_then(|v| v.iter().map(Value::as_f64).collect())
        .ok_or_else(|| format!("{key}: the scale is not a list of numbers"))?;
    if values.len() != ndim {
        return Err(format!("{key}: the scale has {} values but multiscales[0].axes names {ndim} axes", values.len()));
    }
    Ok(values)
}

/// Shape, chunk shape, type and codecs of one level's `.zarray` / `zarr.json`, checked against the axes.
pub fn parse_array(format: ZarrFormat, meta: &Value, level: &str, ndim: usize) -> MetaResult<ArrayFacts> {
    let shape = u64_list(meta.get("shape"), "shape")?;
    let (chunks, stored_type) = match format {
        ZarrFormat::V2 => {
            check_v2_codecs(meta, level)?;
            (u64_list(meta.get("chunks"), "chunks")?, v2_dtype(meta, level)?)
        }
        ZarrFormat::V3 => {
            if meta.get("node_type").and_then(Value::as_str) != Some("array") {
                return Err(format!("node_type is not \"array\": level {level} is not an array"));
            }
            check_v3_codecs(meta.get("codecs"), level)?;
            let grid = meta.get("chunk_grid").and_then(|g| g.get("configuration")).and_then(|c| c.get("chunk_shape"));
            (u64_list(grid, "chunk_grid.configuration.chunk_shape")?, v3_data_type(meta, level)?)
        }
    };
    if shape.len() != ndim {
        return Err(format!("shape {shape:?} has {} dimensions but multiscales[0].axes names {ndim} axes", shape.len()));
    }
    if chunks.len() != ndim || chunks.contains(&0) {
        return Err(format!("the chunk shape {chunks:?} does not fit the shape {shape:?}"));
    }
    Ok(ArrayFacts { shape, chunks, stored_type })
}

fn u64_list(value: Option<&Value>, key: &str) -> MetaResult<Vec<u64>> {
    value
        .and_then(Value::as_array)
        .and_then(|v| v.iter().map(Value::as_u64).collect())
        .ok_or_else(|| format!("{key} is missing or not a list of whole numbers"))
}

/// A v2 `dtype` such as `<i2`, `|u1` or `>f4` (zarrs swaps the big-endian ones).
fn v2_dtype(meta: &Value, level: &str) -> MetaResult<ScalarType> {
    let dtype = meta.get("dtype").and_then(Value::as_str).ok_or("dtype is missing or not a string")?;
    let kind = dtype.trim_start_matches(['<', '>', '|', '=']);
    let ty = match kind {
        "u1" => ScalarType::U8,
        "i1" => ScalarType::I8,
        "u2" => ScalarType::U16,
        "i2" => ScalarType::I16,
        "u4" => ScalarType::U32,
        "i4" => ScalarType::I32,
        "f4" => ScalarType::F32,
        "f8" => ScalarType::F64,
        _ => return Err(unsupported_type(dtype, level)),
    };
    Ok(ty)
}

/// A v3 `data_type` such as `int16`.
fn v3_data_type(meta: &Value, level: &str) -> MetaResult<ScalarType> {
    let name = meta.get("data_type").and_then(Value::as_str).ok_or("data_type is missing or not a string")?;
    [ScalarType::U8, ScalarType::I8, ScalarType::U16, ScalarType::I16, ScalarType::U32, ScalarType::I32, ScalarType::F32, ScalarType::F64]
        .into_iter()
        .find(|ty| ty.name() == name)
        .ok_or_else(|| unsupported_type(name, level))
}

fn unsupported_type(name: &str, level: &str) -> String {
    format!("data type {name} of array {level} is not supported; expected uint8, int8, uint16, int16, uint32, int32, float32 or float64")
}

const V2_COMPRESSORS: [&str; 4] = ["blosc", "zstd", "gzip", "zlib"];
const V3_CODECS: [&str; 6] = ["bytes", "blosc", "zstd", "gzip", "crc32c", "sharding_indexed"];

/// A v2 compressor that zarrs was built with (or none), and no filters.
fn check_v2_codecs(meta: &Value, level: &str) -> MetaResult<()> {
    if let Some(filter) = meta.get("filters").and_then(Value::as_array).and_then(|f| f.first()) {
        let id = filter.get("id").and_then(Value::as_str).unwrap_or("?");
        return Err(format!("filter {id} of array {level} is not supported; expected no filters"));
    }
    match meta.get("compressor") {
        None | Some(Value::Null) => Ok(()),
        Some(compressor) => {
            let id = compressor.get("id").and_then(Value::as_str).unwrap_or("?");
            if V2_COMPRESSORS.contains(&id) {
                Ok(())
            } else {
                Err(format!("codec {id} of array {level} is not supported; expected {} or none", V2_COMPRESSORS.join(", ")))
            }
        }
    }
}

/// Every v3 codec (inside a shard's codecs too) one that zarrs was built with.
fn check_v3_codecs(codecs: Option<&Value>, level: &str) -> MetaResult<()> {
    let list = codecs.and_then(Value::as_array).ok_or("codecs is missing or not a list")?;
    for codec in list {
        let name = codec.as_str().or_else(|| codec.get("name").and_then(Value::as_str)).unwrap_or("?");
        if !V3_CODECS.contains(&name) {
            return Err(format!("codec {name} of array {level} is not supported; expected {}", V3_CODECS.join(", ")));
        }
        if let Some(config) = codec.get("configuration") {
            for inner in ["codecs", "index_codecs"] {
                if let Some(nested) = config.get(inner) {
                    check_v3_codecs(Some(nested), level)?;
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn axes_in_any_subset_and_2d_refused() {
        let layout = parse_axes(&json!({"axes": ["t", "c", "z", "y", "x"]})).unwrap();
        assert_eq!((layout.t, layout.c, layout.xyz, layout.ndim), (Some(0), Some(1), [4, 3, 2], 5));
        let layout = parse_axes(&json!({"axes": [{"name": "c", "type": "channel"}, {"name": "z"}, {"name": "y"}, {"name": "x"}]})).unwrap();
        assert_eq!((layout.t, layout.c, layout.xyz), (None, Some(0), [3, 2, 1]));
        let msg = parse_axes(&json!({"axes": ["y", "x"]})).unwrap_err();
        assert!(msg.contains("multiscales[0].axes are [y, x]") && msg.contains("2D"), "{msg}");
        assert!(parse_axes(&json!({"axes": ["z", "y", "x", "x"]})).unwrap_err().contains("more than once"));
        assert!(parse_axes(&json!({"axes": ["q", "z", "y", "x"]})).unwrap_err().contains("axis q"));
    }

    #[test]
    fn scales_are_checked_and_multiplied_by_the_global_one() {
        let ms = json!({
            "datasets": [{"path": "0", "coordinateTransformations": [{"type": "scale", "scale": [1.5, 2.0, 3.0]}]}],
            "coordinateTransformations": [{"type": "scale", "scale": [2.0, 1.0, 1.0]}],
        });
        assert_eq!(parse_datasets(&ms, 3).unwrap()[0].scale, [3.0, 2.0, 3.0]);
        let msg = parse_datasets(&ms, 4).unwrap_err();
        assert!(msg.starts_with("multiscales[0].coordinateTransformations: the scale has 3 values"), "{msg}");
        let escape = json!({"datasets": [{"path": "../x", "coordinateTransformations": []}]});
        assert!(parse_datasets(&escape, 3).unwrap_err().contains("not a path inside the store"));
    }

    #[test]
    fn types_and_codecs_name_the_array() {
        let v2 = |dtype: &str, compressor: Value| json!({"shape": [2, 3, 4], "chunks": [2, 3, 4], "dtype": dtype, "compressor": compressor, "filters": null});
        let facts = parse_array(ZarrFormat::V2, &v2(">u2", json!({"id": "blosc"})), "s0", 3).unwrap();
        assert_eq!((facts.stored_type, facts.shape), (ScalarType::U16, vec![2, 3, 4]));
        let msg = parse_array(ZarrFormat::V2, &v2("<i8", Value::Null), "s0", 3).unwrap_err();
        assert!(msg.contains("data type <i8 of array s0"), "{msg}");
        let msg = parse_array(ZarrFormat::V2, &v2("<i2", json!({"id": "lzma"})), "s1", 3).unwrap_err();
        assert!(msg.contains("codec lzma of array s1"), "{msg}");
        let msg = parse_array(ZarrFormat::V2, &v2("<i2", Value::Null), "s0", 4).unwrap_err();
        assert!(msg.contains("shape [2, 3, 4] has 3 dimensions"), "{msg}");
        let v3 = json!({"node_type": "array", "shape": [4, 4, 4], "data_type": "float32",
            "chunk_grid": {"name": "regular", "configuration": {"chunk_shape": [2, 2, 2]}},
            "codecs": [{"name": "sharding_indexed", "configuration": {"codecs": [{"name": "bytes"}, {"name": "lz4hc"}]}}]});
        let msg = parse_array(ZarrFormat::V3, &v3, "0", 3).unwrap_err();
        assert!(msg.contains("codec lz4hc of array 0"), "{msg}");
    }
}
