//! A scalar volume's data values as the CPU holds them (issue 28): whole
//! numbers spanning at most 65535 ([`super::fits_16_bits`], nearly all CT and
//! MR) as `u16` codes over a base, `value = base + code as f32` (exact: the
//! sum is a whole number the f32 holds), half the memory of f32; other data as
//! f32. Every consumer reads both through [`ValuesRef`], one code path.

use std::ops::Range;

/// Compact values: `value(i) = base + codes[i] as f32`.
#[derive(Clone, PartialEq)]
pub struct Codes {
    /// The value of code 0 (the smallest value when built by [`ScalarValues::compact`]).
    pub base: f32,
    pub codes: Vec<u16>,
}

/// One data value a voxel, in one of two forms.
#[derive(Clone)]
pub enum ScalarValues {
    F32(Vec<f32>),
    Codes(Codes),
}

/// Values, borrowed: what the mip levels, grids, histograms, the CPU
/// reference and the upload read.
#[derive(Clone, Copy)]
pub enum ValuesRef<'a> {
    F32(&'a [f32]),
    Codes { base: f32, codes: &'a [u16] },
}

impl<'a> ValuesRef<'a> {
    #[inline]
    pub fn len(self) -> usize {
        match self {
            ValuesRef::F32(v) => v.len(),
            ValuesRef::Codes { codes, .. } => codes.len(),
        }
    }

    #[inline]
    pub fn is_empty(self) -> bool {
        self.len() == 0
    }

    /// Value `i`; panics past the end.
    #[inline]
    pub fn get(self, i: usize) -> f32 {
        match self {
            ValuesRef::F32(v) => v[i],
            ValuesRef::Codes { base, codes } => base + codes[i] as f32,
        }
    }

    /// Values `range`.
    #[inline]
    pub fn slice(self, range: Range<usize>) -> ValuesRef<'a> {
        match self {
            ValuesRef::F32(v) => ValuesRef::F32(&v[range]),
            ValuesRef::Codes { base, codes } => ValuesRef::Codes { base, codes: &codes[range] },
        }
    }

    /// The values in order (one match, then a loop per form).
    #[inline]
    pub fn iter(self) -> Iter<'a> {
        match self {
            ValuesRef::F32(v) => Iter::F32(v.iter()),
            ValuesRef::Codes { base, codes } => Iter::Codes(base, codes.iter()),
        }
    }

    /// Consecutive pieces of `n` values (the last may be shorter), for parallel passes.
    pub fn chunks(self, n: usize) -> impl ExactSizeIterator<Item = ValuesRef<'a>> + Clone {
        let len = self.len();
        (0..len.div_ceil(n.max(1))).map(move |c| self.slice(c * n..((c + 1) * n).min(len)))
    }

    /// [`Self::chunks`] as a rayon iterator.
    pub fn par_chunks(self, n: usize) -> impl rayon::iter::IndexedParallelIterator<Item = ValuesRef<'a>> {
        use rayon::prelude::*;
        let len = self.len();
        let n = n.max(1);
        (0..len.div_ceil(n)).into_par_iter().map(move |c| self.slice(c * n..((c + 1) * n).min(len)))
    }

    /// The values as f32, copied.
    pub fn to_vec(self) -> Vec<f32> {
        match self {
            ValuesRef::F32(v) => v.to_vec(),
            ValuesRef::Codes { .. } => self.iter().collect(),
        }
    }

    /// Whether the values are held as codes.
    pub fn is_compact(self) -> bool {
        matches!(self, ValuesRef::Codes { .. })
    }
}

/// [`ValuesRef::iter`].
#[derive(Clone)]
pub enum Iter<'a> {
    F32(std::slice::Iter<'a, f32>),
    Codes(f32, std::slice::Iter<'a, u16>),
}

impl Iterator for Iter<'_> {
    type Item = f32;

    #[inline]
    fn next(&mut self) -> Option<f32> {
        match self {
            Iter::F32(it) => it.next().copied(),
            Iter::Codes(base, it) => it.next().map(|&c| *base + c as f32),
        }
    }

    #[inline]
    fn nth(&mut self, n: usize) -> Option<f32> {
        match self {
            Iter::F32(it) => it.nth(n).copied(),
            Iter::Codes(base, it) => it.nth(n).map(|&c| *base + c as f32),
        }
    }

    #[inline]
    fn size_hint(&self) -> (usize, Option<usize>) {
        match self {
            Iter::F32(it) => it.size_hint(),
            Iter::Codes(_, it) => it.size_hint(),
        }
    }

    /// One match, then the form's own loop (what `for_each`, `sum`, `filter().count()` use).
    #[inline]
    fn fold<B, F: FnMut(B, f32) -> B>(self, init: B, mut f: F) -> B {
        match self {
            Iter::F32(it) => it.fold(init, |acc, &v| f(acc, v)),
            Iter::Codes(base, it) => it.fold(init, |acc, &c| f(acc, base + c as f32)),
        }
    }
}

impl ExactSizeIterator for Iter<'_> {}

impl ScalarValues {
    /// The values borrowed.
    #[inline]
    pub fn as_ref(&self) -> ValuesRef<'_> {
        match self {
            ScalarValues::F32(v) => ValuesRef::F32(v),
            ScalarValues::Codes(c) => ValuesRef::Codes { base: c.base, codes: &c.codes },
        }
    }

    pub fn len(&self) -> usize {
        self.as_ref().len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Value `i`; panics past the end.
    #[inline]
    pub fn get(&self, i: usize) -> f32 {
        self.as_ref().get(i)
    }

    pub fn iter(&self) -> Iter<'_> {
        self.as_ref().iter()
    }

    /// The values as f32, copied.
    pub fn to_vec(&self) -> Vec<f32> {
        self.as_ref().to_vec()
    }

    /// The values as f32, taking them (no copy for the f32 form).
    pub fn into_f32(self) -> Vec<f32> {
        match self {
            ScalarValues::F32(v) => v,
            ScalarValues::Codes(_) => self.to_vec(),
        }
    }

    /// The f32 values to change in place; `None` for codes (whole numbers, never NaN).
    pub fn f32_mut(&mut self) -> Option<&mut Vec<f32>> {
        match self {
            ScalarValues::F32(v) => Some(v),
            ScalarValues::Codes(_) => None,
        }
    }

    pub fn is_compact(&self) -> bool {
        matches!(self, ScalarValues::Codes(_))
    }

    /// f32 `values` as codes over `range[0]` when they fit 16 bits (whole
    /// numbers over a range of at most 65535: `fits`), else as they are.
    /// The codes are built beside the f32 form, which is then dropped (1.5x
    /// the codes' memory for a moment; the common NIfTI file skips the f32
    /// form: [`super::formats`]' decode).
    pub fn compact(values: Vec<f32>, range: [f32; 2], fits: bool) -> Self {
        if !fits || values.is_empty() {
            return ScalarValues::F32(values);
        }
        use rayon::prelude::*;
        let base = range[0];
        let mut codes = vec![0u16; values.len()];
        codes.par_chunks_mut(1 << 16).zip(values.par_chunks(1 << 16)).for_each(|(c, v)| {
            for (c, &v) in c.iter_mut().zip(v) {
                // Exact: v and base are whole numbers within 65535 of each other.
                *c = (v as f64 - base as f64) as u16;
            }
        });
        drop(values);
        ScalarValues::Codes(Codes { base, codes })
    }
}

impl std::fmt::Debug for ValuesRef<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.len() <= 64 {
            f.debug_list().entries(self.iter()).finish()
        } else {
            let form = if self.is_compact() { "u16 codes" } else { "f32" };
            write!(f, "[{} values as {form}]", self.len())
        }
    }
}

/// Equal when every value is (whatever the form).
impl PartialEq for ValuesRef<'_> {
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (ValuesRef::F32(a), ValuesRef::F32(b)) => a == b,
            _ => self.len() == other.len() && self.iter().eq(other.iter()),
        }
    }
}

impl std::fmt::Debug for ScalarValues {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.as_ref().fmt(f)
    }
}

/// Equal when every value is (whatever the form).
impl PartialEq for ScalarValues {
    fn eq(&self, other: &Self) -> bool {
        self.as_ref() == other.as_ref()
    }
}

impl PartialEq<[f32]> for ScalarValues {
    fn eq(&self, other: &[f32]) -> bool {
        self.len() == other.len() && self.iter().eq(other.iter().copied())
    }
}

impl PartialEq<Vec<f32>> for ScalarValues {
    fn eq(&self, other: &Vec<f32>) -> bool {
        *self == other[..]
    }
}

impl<const N: usize> PartialEq<[f32; N]> for ScalarValues {
    fn eq(&self, other: &[f32; N]) -> bool {
        *self == other[..]
    }
}

impl PartialEq<ScalarValues> for Vec<f32> {
    fn eq(&self, other: &ScalarValues) -> bool {
        *other == self[..]
    }
}

impl<'a> From<&'a ScalarValues> for ValuesRef<'a> {
    fn from(v: &'a ScalarValues) -> Self {
        v.as_ref()
    }
}

impl<'a> From<&'a [f32]> for ValuesRef<'a> {
    fn from(v: &'a [f32]) -> Self {
        ValuesRef::F32(v)
    }
}

impl<'a> From<&'a Vec<f32>> for ValuesRef<'a> {
    fn from(v: &'a Vec<f32>) -> Self {
        ValuesRef::F32(v)
    }
}

impl<'a, const N: usize> From<&'a [f32; N]> for ValuesRef<'a> {
    fn from(v: &'a [f32; N]) -> Self {
        ValuesRef::F32(v)
    }
}

impl From<Vec<f32>> for ScalarValues {
    fn from(v: Vec<f32>) -> Self {
        ScalarValues::F32(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_read_back_as_base_plus_code() {
        let v = vec![-1024.0, 3071.0, 0.0, -1000.0];
        let c = ScalarValues::compact(v.clone(), [-1024.0, 3071.0], true);
        assert!(c.is_compact());
        assert_eq!(c, v);
        assert_eq!(c.get(1), 3071.0);
        let ScalarValues::Codes(codes) = &c else { unreachable!() };
        assert_eq!(codes.codes, vec![0, 4095, 1024, 24]);
        let sum: f64 = c.iter().map(f64::from).sum();
        assert_eq!(sum, v.iter().map(|&x| x as f64).sum::<f64>());
        let pieces: Vec<Vec<f32>> = c.as_ref().chunks(3).map(ValuesRef::to_vec).collect();
        assert_eq!(pieces, vec![vec![-1024.0, 3071.0, 0.0], vec![-1000.0]]);
        assert!(!ScalarValues::compact(vec![0.5], [0.5, 0.5], false).is_compact());
    }

    /// Issue 28: a volume held as codes and the same volume held as f32 give the same mip
    /// chain, range grids, skipping ranges and histogram (every consumer reads one accessor).
    #[test]
    fn codes_and_f32_give_the_same_levels_ranges_and_histogram() {
        use crate::volume::f_ranges::RangeGrid;
        use crate::volume::histogram::Histogram;
        use crate::volume::mips::{MipChain, level0};
        use crate::volume::prepared::SkipData;
        use crate::volume::{ScalarData, Volume, VoxelData};
        let dims = [23, 17, 12];
        let n = dims.iter().product::<u32>();
        let values: Vec<f32> = (0..n).map(|i| ((i.wrapping_mul(2654435761) >> 17) % 4000) as f32 - 1024.0).collect();
        let compact = Volume::scalar(dims, values.clone(), "codes");
        let mut plain = compact.clone();
        plain.data = VoxelData::Scalar(ScalarData::as_given(ScalarValues::F32(values.clone())));
        let (c, p) = (compact.scalar_data().unwrap(), plain.scalar_data().unwrap());
        assert!(c.values.is_compact() && !p.values.is_compact());
        assert_eq!((c.range, c.fits_16_bits), (p.range, p.fits_16_bits));
        assert_eq!(c.values, values);
        let (mc, mp) = (MipChain::build(&compact), MipChain::build(&plain));
        assert_eq!(mc, mp, "mip levels");
        for k in 0..mc.level_count() {
            assert_eq!(mc.level(&compact, k).values(), mp.level(&plain, k).values(), "level {k}");
        }
        for cell in [4, 8, 16] {
            let (a, b) = (RangeGrid::build(level0(&compact), cell), RangeGrid::build(level0(&plain), cell));
            assert_eq!(a.ranges, b.ranges, "ranges of cell {cell}");
        }
        let (sc, sp) = (SkipData::build(&compact, &mc), SkipData::build(&plain, &mp));
        assert_eq!(
            sc.f_ranges.iter().map(|g| g.ranges.clone()).collect::<Vec<_>>(),
            sp.f_ranges.iter().map(|g| g.ranges.clone()).collect::<Vec<_>>()
        );
        assert_eq!(Histogram::of_scalar(c, 256).bins, Histogram::of_scalar(p, 256).bins);
    }
}
