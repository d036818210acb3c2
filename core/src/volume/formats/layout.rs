//! Where a scalar file's values lie, as its header says (issue 28): what a
//! loader's header parse hands both to its own in-core read and to the
//! sources that read a run of z planes at a time
//! ([`crate::volume::stream::mapped`]).

use std::path::PathBuf;

use super::{FormatError, ScalarType, decode_values, read_nan_as_zero};

/// The values of a scalar file, described and not yet read.
#[derive(Clone, Debug, PartialEq)]
pub struct DataLayout {
    /// The file the header came from (value errors name it, as the in-core load's do).
    pub header: PathBuf,
    pub dims: [u32; 3],
    /// Volumes one after another (a 4D file's frames), frame 0 first.
    pub frames: u32,
    pub ty: ScalarType,
    pub big_endian: bool,
    /// `raw * slope + inter`, as the in-core load applies it (1 and 0: unscaled).
    pub slope: f64,
    pub inter: f64,
    pub spacing: [f32; 3],
    /// The in-core load's notes.
    pub notes: Vec<String>,
    pub stored: Stored,
}

/// How a file holds its values.
#[derive(Clone, Debug, PartialEq)]
pub enum Stored {
    /// Uncompressed, from byte `offset` of `file`, which holds all `frames`
    /// (checked against the file's size by the header parse).
    Plain { file: PathBuf, offset: u64 },
    /// A gzip (or, with `zlib`, a zlib) stream from byte `offset` of `file`,
    /// whose first `skip` decompressed bytes come before the values;
    /// `ends` when the stream must end after the last frame.
    Deflated { file: PathBuf, offset: u64, skip: u64, zlib: bool, ends: bool },
    /// Spread over several data files (an NRRD `LIST` or pattern).
    Split { files: usize },
}

impl DataLayout {
    /// Bytes of one plane of values as stored.
    pub fn plane_bytes(&self) -> u64 {
        self.dims[0] as u64 * self.dims[1] as u64 * self.ty.size() as u64
    }

    /// Bytes of one frame as stored.
    pub fn frame_bytes(&self) -> u64 {
        self.plane_bytes() * self.dims[2] as u64
    }

    /// The values of planes `[z0, z1)` of `frame` from their stored bytes,
    /// with the in-core load's rules (byte order, slope and intercept, NaN
    /// read as 0, infinite values refused naming the voxel and frame of the
    /// whole file).
    pub fn decode_planes(&self, bytes: &[u8], frame: u32, z0: u32, z1: u32) -> Result<Vec<f32>, FormatError> {
        let [nx, ny, _] = self.dims;
        let mut values = decode_values(&self.header, bytes, [nx, ny, z1 - z0], self.ty, self.big_endian, self.slope, self.inter)
            .map_err(|e| e.in_whole_volume(self.dims, frame, z0))?;
        read_nan_as_zero(&mut values);
        Ok(values)
    }
}
