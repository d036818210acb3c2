//! OME-Zarr image stores: 0.4 (Zarr v2: `.zgroup`, `.zattrs`, `.zarray`) and 0.5 (Zarr v3:
//! `zarr.json` with `attributes.ome`), in a folder or over HTTP(S).
//!
//! The multiscales metadata is parsed here ([`metadata`]); the arrays are decoded by `zarrs`
//! (codecs blosc, zstd, gzip, zlib, crc32c, sharding, or none).
//!
//! Two ways in:
//! - [`OmeZarr::open`] reads the metadata only: the pyramid's [`ZarrLevel`]s (dims, spacing and
//!   chunk shape, x first), the frame and channel counts and the stored type. Then
//!   [`OmeZarr::read_box`] decodes one box of one level, frame and channel, reading only the chunks
//!   the box touches: this is what out-of-core rendering reads its bricks from.
//! - [`load`] gives the whole of level 0 (every frame, one channel) as a [`ScalarField`].
//!
//! The rules:
//! - Axes: `multiscales[0].axes` names some of t, c, z, y, x (any order; z, y and x are needed, a 2D
//!   image is refused). The last OME axis, x, is the fastest in C order, as volwb's first index is.
//! - Spacing: the `scale` of each dataset's `coordinateTransformations` (times the global one, if
//!   any); translations are not applied, as other formats' origins are not.
//! - Time: a t axis gives frames (SPEC §8), all of them read by [`load`], within the load limits.
//! - Channel: a c axis holds channels; one is read (0 unless asked), a channel past the count is an
//!   error naming the store and the count.
//! - A chunk missing from the store is the array's fill value (the Zarr rule: writers leave out
//!   chunks that hold only the fill value); a chunk that is there but does not decode is an error
//!   naming its key.
//! - Every error is one line that starts with the file (or URL) it is about: the store, a
//!   metadata file (with the key that is wrong), or a chunk.

pub mod http;
pub mod metadata;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde_json::Value;
use zarrs::array::{Array, ArraySubset};
use zarrs::filesystem::FilesystemStore;
use zarrs::storage::{ReadableStorageTraits, StoreKey};

use super::{FormatError, LoadLimits, ScalarField, ScalarType, check_dims, check_frames, header_err, refuse_infinite, sanitize_spacing};
use metadata::{AxisLayout, ZarrFormat};

type StoredArray = Array<dyn ReadableStorageTraits>;

/// One level of the pyramid, in volwb's axis order (x first).
#[derive(Clone, Debug, PartialEq)]
pub struct ZarrLevel {
    /// The dataset's path inside the store (`s0`, `0`, ...).
    pub path: String,
    pub dims: [u64; 3],
    /// World size of a voxel along x, y, z (the dataset's scale).
    pub spacing: [f64; 3],
    /// The chunk shape along x, y, z: the unit that is read and decoded.
    pub chunk: [u64; 3],
}

/// An opened store: its metadata, and its arrays ready to decode boxes of.
pub struct OmeZarr {
    /// The folder or URL as given, as errors name it.
    location: String,
    format: ZarrFormat,
    layout: AxisLayout,
    levels: Vec<ZarrLevel>,
    arrays: Vec<StoredArray>,
    frames: u32,
    channels: u32,
    stored_type: ScalarType,
    limits: LoadLimits,
}

/// Whether `path` names an OME-Zarr store: an `http(s)://` URL, a name ending in `.zarr`, or a
/// folder holding `zarr.json`, `.zattrs` or `.zgroup`.
pub fn is_store(path: &Path) -> bool {
    let text = path.to_string_lossy();
    let name = text.trim_end_matches('/').to_ascii_lowercase();
    is_url(&text)
        || name.ends_with(".zarr")
        || (path.is_dir() && ["zarr.json", ".zattrs", ".zgroup"].iter().any(|f| path.join(f).is_file()))
}

fn is_url(text: &str) -> bool {
    let lower = text.to_ascii_lowercase();
    lower.starts_with("http://") || lower.starts_with("https://")
}

/// Level 0 of the store at `path` (a folder or URL): every frame of `channel` (0 when `None`).
pub fn load(path: &Path, limits: &LoadLimits, channel: Option<u32>) -> Result<ScalarField, FormatError> {
    let store = OmeZarr::open(&path.to_string_lossy(), limits)?;
    let level = &store.levels[0];
    let dims = check_dims(path, level.dims, limits)?;
    let frames = check_frames(path, dims, store.frames as u64, limits)?;
    let channel = store.channel_index(channel)?;
    let per_frame = dims.iter().map(|&d| d as usize).product::<usize>();
    let mut values = vec![0.0f32; per_frame * frames as usize];
    for (frame, out) in values.chunks_exact_mut(per_frame).enumerate() {
        store.read_box_into(0, frame as u32, channel, [0; 3], level.dims, out)?;
    }
    refuse_infinite(path, &values, dims)?;
    let mut notes = vec![format!("{}, {} levels; level 0 ({}) read", store.format.name(), store.levels.len(), level.path)];
    if store.channels > 1 {
        notes.push(format!("channel {channel} of {}", store.channels));
    }
    if frames > 1 {
        notes.push(format!("4D store: {frames} frames"));
    }
    let spacing = sanitize_spacing(level.spacing, &store.location, &mut notes);
    Ok(ScalarField { dims, spacing, values: values.into(), frames, stored_type: store.stored_type, notes, extras: Default::default() })
}

impl OmeZarr {
    /// Reads the metadata of the store at `location` (a folder, or an `http(s)://` URL); decodes
    /// nothing. Boxes read later are checked against `limits`.
    pub fn open(location: &str, limits: &LoadLimits) -> Result<OmeZarr, FormatError> {
        let location = location.trim_end_matches('/').to_owned();
        let store = open_storage(&location)?;
        let (format, group_file, group) = read_group(&store, &location)?;
        let in_group = |msg: String| header_err(&shown_key(&location, group_file), msg);
        let ome = metadata::ome_attributes(format, &group).map_err(in_group)?;
        let multiscale = metadata::first_multiscale(ome).map_err(in_group)?;
        let layout = metadata::parse_axes(multiscale).map_err(in_group)?;
        let datasets = metadata::parse_datasets(multiscale, layout.ndim).map_err(in_group)?;
        let mut opened = OmeZarr {
            location,
            format,
            layout,
            levels: Vec::new(),
            arrays: Vec::new(),
            frames: 0,
            channels: 0,
            stored_type: ScalarType::U8,
            limits: *limits,
        };
        for dataset in &datasets {
            opened.open_level(&store, dataset)?;
        }
        Ok(opened)
    }

    /// Reads one level's array metadata, checks it against the axes and level 0, opens its array.
    fn open_level(&mut self, store: &Arc<dyn ReadableStorageTraits>, dataset: &metadata::DatasetEntry) -> Result<(), FormatError> {
        let key = format!("{}/{}", dataset.path, self.format.array_file());
        let file = shown_key(&self.location, &key);
        let level_name = format!("level {} ({})", self.levels.len(), dataset.path);
        let meta = read_json(store, &self.location, &key)?
            .ok_or_else(|| header_err(&file, format!("missing: the array metadata of {level_name} named by multiscales[0].datasets")))?;
        let in_file = |msg: String| header_err(&file, msg);
        let facts = metadata::parse_array(self.format, &meta, &dataset.path, self.layout.ndim).map_err(in_file)?;
        let (frames, channels) = (self.layout.frames_of(&facts.shape), self.layout.channels_of(&facts.shape));
        if let Some(first) = self.levels.first() {
            if (frames, channels) != (self.frames as u64, self.channels as u64) || facts.stored_type != self.stored_type {
                return Err(in_file(format!(
                    "shape {:?} of {} has {frames} frames and {channels} channels of {}, but level 0 ({}) has {} and {} of {}",
                    facts.shape, level_name, facts.stored_type, first.path, self.frames, self.channels, self.stored_type
                )));
            }
        } else {
            let count =
                |n: u64, what: &str| u32::try_from(n).map_err(|_| in_file(format!("shape {:?}: {n} {what} is too many", facts.shape)));
            (self.frames, self.channels) = (count(frames, "frames")?, count(channels, "channels")?);
            self.stored_type = facts.stored_type;
        }
        let array = Array::open(store.clone(), &format!("/{}", dataset.path))
            .map_err(|e| in_file(format!("array {} does not open: {e}", dataset.path)))?;
        self.levels.push(ZarrLevel {
            path: dataset.path.clone(),
            dims: self.layout.spatial(&facts.shape),
            spacing: self.layout.spatial(&dataset.scale),
            chunk: self.layout.spatial(&facts.chunks),
        });
        self.arrays.push(array);
        Ok(())
    }

    /// The folder or URL, as errors name it.
    pub fn location(&self) -> &str {
        &self.location
    }

    /// The pyramid, level 0 (full resolution) first.
    pub fn levels(&self) -> &[ZarrLevel] {
        &self.levels
    }

    /// Time points: the length of the t axis, 1 without one.
    pub fn frames(&self) -> u32 {
        self.frames
    }

    /// Channels: the length of the c axis, 1 without one.
    pub fn channels(&self) -> u32 {
        self.channels
    }

    pub fn stored_type(&self) -> ScalarType {
        self.stored_type
    }

    /// `channel` (0 when `None`) checked against the channel count.
    pub fn channel_index(&self, channel: Option<u32>) -> Result<u32, FormatError> {
        let channel = channel.unwrap_or(0);
        if channel >= self.channels {
            let has = if self.layout.c.is_some() { "its c axis has" } else { "it has no c axis:" };
            return Err(header_err(
                Path::new(&self.location),
                format!("channel {channel} asked for, but {has} {} channel(s) (0..={})", self.channels, self.channels - 1),
            ));
        }
        Ok(channel)
    }

    /// The values of the box `min..max` (x, y, z; `max` exclusive) of `level` at `frame` and
    /// `channel`, x fastest, then y, then z. Only the chunks the box touches are read.
    pub fn read_box(&self, level: usize, frame: u32, channel: u32, min: [u64; 3], max: [u64; 3]) -> Result<Vec<f32>, FormatError> {
        let voxels = self.check_box(level, frame, channel, min, max)?;
        let mut out = vec![0.0f32; voxels];
        self.read_box_into(level, frame, channel, min, max, &mut out)?;
        Ok(out)
    }

    /// [`OmeZarr::read_box`] into `out` (`len` = the box's voxels).
    pub fn read_box_into(
        &self,
        level: usize,
        frame: u32,
        channel: u32,
        min: [u64; 3],
        max: [u64; 3],
        out: &mut [f32],
    ) -> Result<(), FormatError> {
        let voxels = self.check_box(level, frame, channel, min, max)?;
        assert_eq!(out.len(), voxels, "read_box_into: out holds {} values, the box {voxels}", out.len());
        let array = &self.arrays[level];
        let lo_hi = self.box_ranges(frame, channel, min, max);
        let chunk_shape = self.chunk_shape_of(level);
        let first: Vec<u64> = lo_hi.iter().zip(&chunk_shape).map(|(r, c)| r.start / c).collect();
        let last: Vec<u64> = lo_hi.iter().zip(&chunk_shape).map(|(r, c)| (r.end - 1) / c).collect();
        let mut chunk = first.clone();
        loop {
            let ranges: Vec<std::ops::Range<u64>> = (0..chunk.len())
                .map(|d| {
                    let (start, end) = (chunk[d] * chunk_shape[d], (chunk[d] + 1) * chunk_shape[d]);
                    start.max(lo_hi[d].start)..end.min(lo_hi[d].end)
                })
                .collect();
            let values = self.read_chunk_part(array, &chunk, &ranges)?;
            self.scatter(&values, &ranges, min, max, out);
            if !next_index(&mut chunk, &first, &last) {
                return Ok(());
            }
        }
    }

    /// The box checked: level, frame and channel in range, `min < max <= dims`, within the limits.
    fn check_box(&self, level: usize, frame: u32, channel: u32, min: [u64; 3], max: [u64; 3]) -> Result<usize, FormatError> {
        let fail = |msg: String| Err(header_err(Path::new(&self.location), msg));
        let Some(zl) = self.levels.get(level) else {
            return fail(format!("level {level} asked for; the store has {} levels", self.levels.len()));
        };
        if frame >= self.frames || channel >= self.channels {
            return fail(format!(
                "frame {frame}, channel {channel} asked for; the store has {} frames, {} channels",
                self.frames, self.channels
            ));
        }
        if (0..3).any(|i| min[i] >= max[i] || max[i] > zl.dims[i]) {
            return fail(format!("box {min:?}..{max:?} is empty or not inside level {level}'s dims {:?}", zl.dims));
        }
        let size = [max[0] - min[0], max[1] - min[1], max[2] - min[2]];
        if let Some(why) = super::dims_problem(size, &self.limits) {
            return fail(format!("box {min:?}..{max:?}: {why}"));
        }
        Ok(size.iter().product::<u64>() as usize)
    }

    /// The range of every array dimension the box covers (t and c: the one frame and channel).
    fn box_ranges(&self, frame: u32, channel: u32, min: [u64; 3], max: [u64; 3]) -> Vec<std::ops::Range<u64>> {
        let mut ranges = vec![0..1; self.layout.ndim];
        if let Some(t) = self.layout.t {
            ranges[t] = frame as u64..frame as u64 + 1;
        }
        if let Some(c) = self.layout.c {
            ranges[c] = channel as u64..channel as u64 + 1;
        }
        for (axis, &dim) in self.layout.xyz.iter().enumerate() {
            ranges[dim] = min[axis]..max[axis];
        }
        ranges
    }

    /// The chunk shape along every array dimension.
    fn chunk_shape_of(&self, level: usize) -> Vec<u64> {
        let array = &self.arrays[level];
        let origin = vec![0; self.layout.ndim];
        array.chunk_shape(&origin).map(|s| s.iter().map(|n| n.get()).collect()).unwrap_or_else(|_| vec![1; self.layout.ndim])
    }

    /// The part `ranges` of the chunk `chunk` (array order), decoded to f32 in C order.
    fn read_chunk_part(&self, array: &StoredArray, chunk: &[u64], ranges: &[std::ops::Range<u64>]) -> Result<Vec<f32>, FormatError> {
        let subset = ArraySubset::new_with_ranges(ranges);
        let decoded = subset_as_f32(array, self.stored_type, &subset);
        decoded.map_err(|e| {
            let key = array.chunk_key(chunk);
            header_err(&shown_key(&self.location, key.as_str()), format!("chunk {chunk:?} of array {} does not decode: {e}", array.path()))
        })
    }

    /// Puts the C-ordered `values` of `ranges` where they go in the x-fastest box `min..max`.
    fn scatter(&self, values: &[f32], ranges: &[std::ops::Range<u64>], min: [u64; 3], max: [u64; 3], out: &mut [f32]) {
        let lengths: Vec<usize> = ranges.iter().map(|r| (r.end - r.start) as usize).collect();
        let mut strides = vec![1usize; lengths.len()];
        for d in (0..lengths.len().saturating_sub(1)).rev() {
            strides[d] = strides[d + 1] * lengths[d + 1];
        }
        let [sx, sy, sz] = self.layout.xyz.map(|d| strides[d]);
        let [nx, ny, nz] = self.layout.xyz.map(|d| lengths[d]);
        let [ox, oy, oz] = self.layout.xyz.map(|d| ranges[d].start);
        let (bx, by) = ((max[0] - min[0]) as usize, (max[1] - min[1]) as usize);
        for z in 0..nz {
            for y in 0..ny {
                let at = (ox - min[0]) as usize + bx * ((oy - min[1]) as usize + y + by * ((oz - min[2]) as usize + z));
                for x in 0..nx {
                    out[at + x] = values[x * sx + y * sy + z * sz];
                }
            }
        }
    }
}

/// Steps `index` to the next chunk between `first` and `last` (inclusive, last dimension
/// fastest); false after the last.
fn next_index(index: &mut [u64], first: &[u64], last: &[u64]) -> bool {
    for d in (0..index.len()).rev() {
        if index[d] < last[d] {
            index[d] += 1;
            return true;
        }
        index[d] = first[d];
    }
    false
}

/// `array`'s `subset` decoded as its stored type, each value as f32.
fn subset_as_f32(array: &StoredArray, ty: ScalarType, subset: &ArraySubset) -> Result<Vec<f32>, zarrs::array::ArrayError> {
    macro_rules! as_f32 {
        ($t:ty) => {
            array.retrieve_array_subset::<Vec<$t>>(subset)?.into_iter().map(|v| v as f32).collect()
        };
    }
    Ok(match ty {
        ScalarType::U8 => as_f32!(u8),
        ScalarType::I8 => as_f32!(i8),
        ScalarType::U16 => as_f32!(u16),
        ScalarType::I16 => as_f32!(i16),
        ScalarType::U32 => as_f32!(u32),
        ScalarType::I32 => as_f32!(i32),
        ScalarType::F32 => as_f32!(f32),
        ScalarType::F64 => as_f32!(f64),
    })
}

/// A key of the store as errors show it: `location/key`.
fn shown_key(location: &str, key: &str) -> PathBuf {
    PathBuf::from(format!("{location}/{key}"))
}

/// The store behind a folder or URL.
fn open_storage(location: &str) -> Result<Arc<dyn ReadableStorageTraits>, FormatError> {
    if is_url(location) {
        return Ok(Arc::new(http::HttpStore::new(location)));
    }
    let path = Path::new(location);
    let meta = std::fs::metadata(path).map_err(super::io_err(path))?;
    if !meta.is_dir() {
        return Err(header_err(path, "is not a folder; an OME-Zarr store is a folder (or an http(s):// URL)"));
    }
    let store = FilesystemStore::new(path).map_err(|e| header_err(path, e.to_string()))?;
    Ok(Arc::new(store))
}

/// The group metadata: `zarr.json` (v3) or `.zattrs` (v2), which file it was, and its JSON.
fn read_group(store: &Arc<dyn ReadableStorageTraits>, location: &str) -> Result<(ZarrFormat, &'static str, Value), FormatError> {
    if let Some(json) = read_json(store, location, "zarr.json")? {
        return Ok((ZarrFormat::V3, "zarr.json", json));
    }
    if let Some(json) = read_json(store, location, ".zattrs")? {
        return Ok((ZarrFormat::V2, ".zattrs", json));
    }
    let has_zgroup = store_get(store, location, ".zgroup")?.is_some();
    let path = Path::new(location);
    Err(if has_zgroup {
        header_err(&shown_key(location, ".zattrs"), "missing: an OME-Zarr 0.4 group keeps its multiscales there")
    } else {
        header_err(path, "no zarr.json, .zattrs or .zgroup: not a Zarr store")
    })
}

/// The JSON at `key`, `None` when the key is missing.
fn read_json(store: &Arc<dyn ReadableStorageTraits>, location: &str, key: &str) -> Result<Option<Value>, FormatError> {
    let Some(bytes) = store_get(store, location, key)? else {
        return Ok(None);
    };
    serde_json::from_slice(&bytes).map(Some).map_err(|e| header_err(&shown_key(location, key), format!("not valid JSON: {e}")))
}

fn store_get(store: &Arc<dyn ReadableStorageTraits>, location: &str, key: &str) -> Result<Option<zarrs::storage::Bytes>, FormatError> {
    let shown = shown_key(location, key);
    let store_key = StoreKey::new(key).map_err(|e| header_err(&shown, e.to_string()))?;
    store.get(&store_key).map_err(|e| header_err(&shown, e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunk_indices_step_last_dimension_fastest() {
        let (first, last) = ([0, 1], [1, 2]);
        let mut index = first;
        let mut seen = vec![index];
        while next_index(&mut index, &first, &last) {
            seen.push(index);
        }
        assert_eq!(seen, [[0, 1], [0, 2], [1, 1], [1, 2]]);
    }

    #[test]
    fn stores_are_told_by_name_url_or_contents() {
        assert!(is_store(Path::new("http://localhost:8000/a.ome.zarr")));
        assert!(is_store(Path::new("HTTPS://example.org/x")));
        assert!(is_store(Path::new("/no/such/thing.zarr/")));
        assert!(!is_store(Path::new("data/scalar/dicom-ct5n")));
        assert!(!is_store(Path::new("data/scalar/anatomical.nii")));
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join(".zgroup"), b"{\"zarr_format\": 2}").unwrap();
        assert!(is_store(dir.path()));
        let msg = OmeZarr::open(&dir.path().to_string_lossy(), &LoadLimits::default()).err().unwrap().to_string();
        assert!(msg.contains(".zattrs: missing"), "{msg}");
    }
}
