//! Scalar files read a run of z planes at a time (issue 28): uncompressed
//! raw, NIfTI, NRRD and MetaImage files through a memory map, compressed
//! ones (`.nii.gz`, NRRD `encoding: gzip`, MetaImage `CompressedData`)
//! decoded forward from the start of their stream.
//!
//! Each format's own header parse says where the values lie
//! ([`DataLayout`]), and [`DataLayout::decode_planes`] applies the in-core
//! load's value rules (byte order, slope and intercept, NaN refused), so a
//! run of planes holds exactly the in-core load's values.
//!
//! - Mapped: nothing is read at open beyond the header; a run's planes are
//!   paged in by the OS as they are decoded, and may be paged out again
//!   (they are the file's pages, not the process's own memory). The map
//!   covers the whole file, whose size the header parse checked; a file that
//!   another program shortens while it is mapped ends the process (SIGBUS),
//!   as with any memory map.
//! - Deflated: one decoder goes forward through the stream. A run that
//!   starts before the decoder's position (less the last [`TAIL_PLANES`]
//!   planes, which are kept for the streaming build's one-plane halo)
//!   restarts it from the stream's start: that run costs a decode of
//!   everything before it. The streaming build reads its two passes upwards
//!   (two decodes of the stream). A frame's slabs are read upwards (one
//!   decode, and one more when the last slab, held down to the volume's top
//!   plane, starts more than [`TAIL_PLANES`] before where the one below it
//!   ended), and downwards when the eye is past the first plane
//!   (`src/render/slabs.rs`): there each slab the slab cache misses
//!   restarts the decoder.

use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::Path;
use std::sync::Mutex;

use glam::Vec3;

use super::{PlaneSource, STREAM_LIMITS};
use crate::volume::formats::layout::{DataLayout, Stored};
use crate::volume::formats::{FileFormat, FormatError, ScalarType, io_err, metaimage, nifti, nrrd, raw, skip_decompressed};

/// Planes before a decoder's position kept to serve a run that starts
/// there: the build's pass 2 reads one plane of each neighbour run, and a
/// frame's slabs going up overlap by two aprons (`src/render/slabs.rs`
/// `APRON`, 2 planes).
pub const TAIL_PLANES: u32 = 4;

/// The layout of `path` when it is one of the files these sources read
/// (NIfTI `.nii`/`.nii.gz`/`.hdr`, NRRD, MetaImage, a raw file with its dims
/// and scalar type in the name), read within [`STREAM_LIMITS`]; `None` for
/// any other file.
pub fn layout_of(path: &Path) -> Option<Result<DataLayout, FormatError>> {
    let name = path.file_name()?.to_string_lossy().to_ascii_lowercase();
    Some(match FileFormat::of(&name)? {
        FileFormat::Nifti => nifti::layout(path, &STREAM_LIMITS),
        FileFormat::Nrrd => nrrd::layout(path, &STREAM_LIMITS),
        FileFormat::MetaImage => metaimage::layout(path, &STREAM_LIMITS),
        FileFormat::Raw => {
            let (dims, ty) = raw::dims_and_type_from_name(&name)?;
            raw::layout(path, dims, ty, &STREAM_LIMITS)
        }
        FileFormat::Mgh => return None,
    })
}

/// One frame of a scalar file's values, read a run of planes at a time.
pub struct FilePlanes {
    layout: DataLayout,
    name: String,
    /// The frame read (a 4D file's `time`, the last past the end).
    frame: u32,
    reader: Reader,
    /// One-line facts for the user: the in-core load's notes, and how the file is read.
    pub notes: Vec<String>,
}

enum Reader {
    /// The file mapped whole; the frame's values from byte `start`.
    Mapped {
        map: memmap2::Mmap,
        start: usize,
    },
    Deflated(Mutex<Inflating>),
}

/// A decoder's place in a compressed stream.
struct Inflating {
    reader: Option<Box<dyn Read + Send>>,
    /// The plane the reader gives next.
    next: u32,
    /// Stored bytes of the planes just before `next` (at most [`TAIL_PLANES`]).
    tail: Vec<u8>,
    /// Times the decoder started from the stream's start.
    starts: u64,
}

impl FilePlanes {
    /// Frame `time` (the last one when past the end) of the file `layout`
    /// describes; `name` is how messages name it. A file too short for its
    /// header's data is refused here, naming the file and the byte counts;
    /// an NRRD split over several data files is refused too.
    pub fn open(layout: DataLayout, name: &str, time: u32) -> Result<Self, FormatError> {
        let frame = time.min(layout.frames - 1);
        let frame_bytes = layout.frame_bytes();
        let mut notes = layout.notes.clone();
        if layout.frames > 1 {
            notes.push(format!("frame {frame} of {} streamed", layout.frames));
        }
        let reader = match &layout.stored {
            Stored::Plain { file, offset } => {
                let f = std::fs::File::open(file).map_err(io_err(file))?;
                // SAFETY: the map is only read, as bytes; a file changed by
                // another program while mapped gives other values (and, shortened,
                // SIGBUS), which the module's docs say.
                let map = unsafe { memmap2::Mmap::map(&f) }.map_err(io_err(file))?;
                let start = offset + frame as u64 * frame_bytes;
                let want = offset + layout.frames as u64 * frame_bytes;
                if (map.len() as u64) < want {
                    return Err(FormatError::Size {
                        path: file.clone(),
                        actual: (map.len() as u64).saturating_sub(*offset),
                        expected: want - offset,
                        what: format!("{:?} x {} frames of {} mapped", layout.dims, layout.frames, layout.ty),
                    });
                }
                #[cfg(unix)]
                let _ = map.advise(memmap2::Advice::Sequential);
                notes.push("read through a memory map".into());
                Reader::Mapped { map, start: start as usize }
            }
            Stored::Deflated { zlib, .. } => {
                notes.push(format!("a {} stream decoded a run of planes at a time", if *zlib { "zlib" } else { "gzip" }));
                Reader::Deflated(Mutex::new(Inflating { reader: None, next: 0, tail: Vec::new(), starts: 0 }))
            }
            Stored::Split { files } => {
                return Err(crate::volume::formats::header_err(
                    &layout.header,
                    format!("the values are split over {files} data files, which are not read a slab at a time"),
                ));
            }
        };
        Ok(Self { layout, name: name.to_owned(), frame, reader, notes })
    }

    /// `path`'s layout ([`layout_of`]) opened at frame `time`; `None` for a
    /// file these sources do not read.
    pub fn open_path(path: &Path, time: u32) -> Option<Result<Self, FormatError>> {
        let layout = layout_of(path)?;
        Some(layout.and_then(|l| Self::open(l, &path.display().to_string(), time)))
    }

    /// What the header says of the values.
    pub fn layout(&self) -> &DataLayout {
        &self.layout
    }

    /// Whether the file is read through a memory map (else decoded).
    pub fn is_mapped(&self) -> bool {
        matches!(self.reader, Reader::Mapped { .. })
    }

    /// Times a compressed stream's decoder started from its start (0 for a map).
    pub fn decoder_starts(&self) -> u64 {
        match &self.reader {
            Reader::Mapped { .. } => 0,
            Reader::Deflated(state) => state.lock().unwrap_or_else(|p| p.into_inner()).starts,
        }
    }

    /// A decoder at the start of the frame's values.
    fn start_decoder(&self) -> Result<Box<dyn Read + Send>, FormatError> {
        let Stored::Deflated { file, offset, skip, zlib, .. } = &self.layout.stored else { unreachable!("a compressed layout") };
        let mut f = std::fs::File::open(file).map_err(io_err(file))?;
        f.seek(SeekFrom::Start(*offset)).map_err(io_err(file))?;
        let f = BufReader::with_capacity(1 << 20, f);
        let mut r: Box<dyn Read + Send> =
            if *zlib { Box::new(flate2::read::ZlibDecoder::new(f)) } else { Box::new(flate2::read::GzDecoder::new(f)) };
        let before = skip + self.frame as u64 * self.layout.frame_bytes();
        let until = format!("the values of frame {} at byte {before}", self.frame);
        skip_decompressed(file, self.what(), &mut r, before, &until)?;
        Ok(r)
    }

    fn what(&self) -> &'static str {
        match &self.layout.stored {
            Stored::Deflated { zlib: true, .. } => "zlib",
            _ => "gzip",
        }
    }

    /// Stored bytes of planes `[z0, z1)` from the decoder, restarting it when
    /// the run starts before what it still has.
    fn inflate(&self, state: &mut Inflating, z0: u32, z1: u32) -> Result<Vec<u8>, FormatError> {
        let plane = self.layout.plane_bytes() as usize;
        let held = (state.tail.len() / plane) as u32;
        if state.reader.is_none() || z0 < state.next - held {
            state.reader = Some(self.start_decoder()?);
            (state.next, state.tail) = (0, Vec::new());
            state.starts += 1;
        }
        let mut out = Vec::with_capacity((z1 - z0) as usize * plane);
        let first_held = state.next - (state.tail.len() / plane) as u32;
        if z0 < state.next {
            let from = (z0 - first_held) as usize * plane;
            let to = (z1.min(state.next) - first_held) as usize * plane;
            out.extend_from_slice(&state.tail[from..to]);
        }
        let file = match &self.layout.stored {
            Stored::Deflated { file, .. } => file.clone(),
            _ => unreachable!("a compressed layout"),
        };
        let what = self.what();
        let reader = state.reader.as_mut().expect("started");
        let frame_bytes = self.layout.frame_bytes();
        let corrupt = |e: std::io::Error| FormatError::Compressed { path: file.clone(), msg: format!("corrupt {what} stream: {e}") };
        let ends_short = |got: u64| FormatError::Compressed {
            path: file.clone(),
            msg: format!("the {what} stream ends after {got} bytes of the values; the header says {frame_bytes} bytes"),
        };
        // Planes skipped up to z0, then those of the run.
        if state.next < z0 {
            let skip = (z0 - state.next) as u64 * plane as u64;
            let got = std::io::copy(&mut reader.take(skip), &mut std::io::sink()).map_err(&corrupt)?;
            if got != skip {
                state.reader = None;
                return Err(ends_short(state.next as u64 * plane as u64 + got));
            }
            state.next = z0;
        }
        if state.next < z1 {
            let start = out.len();
            out.resize(start + (z1 - state.next) as usize * plane, 0);
            let got = read_full(reader, &mut out[start..]).map_err(&corrupt)?;
            if got != out.len() - start {
                state.reader = None;
                return Err(ends_short(state.next as u64 * plane as u64 + got as u64));
            }
            state.next = z1;
            let keep = (TAIL_PLANES.min(z1 - z0) as usize) * plane;
            state.tail = out[out.len() - keep..].to_vec();
        }
        let last = self.frame + 1 == self.layout.frames;
        if z1 == self.layout.dims[2] && last && matches!(self.layout.stored, Stored::Deflated { ends: true, .. }) {
            let mut more = [0u8; 1];
            let n = read_full(reader, &mut more).map_err(&corrupt)?;
            if n > 0 {
                return Err(FormatError::Compressed {
                    path: file,
                    msg: format!("the {what} stream holds more than the {} bytes the header says", frame_bytes * self.layout.frames as u64),
                });
            }
        }
        Ok(out)
    }
}

/// Reads until `buf` is full or the stream ends: the bytes read.
fn read_full(r: &mut dyn Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match r.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

impl PlaneSource for FilePlanes {
    fn dims(&self) -> [u32; 3] {
        self.layout.dims
    }
    fn spacing(&self) -> Vec3 {
        Vec3::from(self.layout.spacing)
    }
    fn name(&self) -> &str {
        &self.name
    }
    fn stored_type(&self) -> ScalarType {
        self.layout.ty
    }
    fn read_planes(&self, z0: u32, z1: u32) -> Result<Vec<f32>, FormatError> {
        assert!(z0 <= z1 && z1 <= self.layout.dims[2], "planes {z0}..{z1} of {}", self.layout.dims[2]);
        let plane = self.layout.plane_bytes() as usize;
        match &self.reader {
            Reader::Mapped { map, start } => {
                let (from, to) = (start + z0 as usize * plane, start + z1 as usize * plane);
                let values = self.layout.decode_planes(&map[from..to], self.frame, z0, z1);
                // The run's pages leave this process's resident set (they stay
                // in the page cache): the file is never resident whole here.
                #[cfg(unix)]
                if to > from {
                    // SAFETY: the map is a read-only shared file mapping and
                    // no borrow of it outlives `decode_planes`; after
                    // MADV_DONTNEED its pages read the file's bytes again.
                    let _ = unsafe { map.unchecked_advise_range(memmap2::UncheckedAdvice::DontNeed, from, to - from) };
                }
                values
            }
            Reader::Deflated(state) => {
                let mut state = state.lock().unwrap_or_else(|p| p.into_inner());
                let bytes = self.inflate(&mut state, z0, z1)?;
                drop(state);
                self.layout.decode_planes(&bytes, self.frame, z0, z1)
            }
        }
    }
}

#[cfg(test)]
mod tests;
