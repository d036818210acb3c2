//! Segmented palette colour lookup tables (PS3.3 C.7.9.2): a table stored as segments, each an
//! opcode, a length and its data. Discrete segments (0) list entries; linear segments (1) run
//! from the previous entry to a new value; indirect segments (2) copy earlier segments again.
//!
//! The items are 16-bit words for 16-bit entries and bytes for 8-bit entries, and an indirect
//! segment's offset counts items from the start of the data, as pydicom and GDCM read them (the
//! standard calls it a byte offset; the files in use count items).

/// Segment opcodes (PS3.3 Table C.7-24).
const DISCRETE: u16 = 0;
const LINEAR: u16 = 1;
const INDIRECT: u16 = 2;

/// The table of `count` entries that the segments `items` (16-bit items when `wide`, else 8-bit)
/// expand to. A table that expands past `count` keeps its first `count` entries (the pixels
/// index no further); one that falls short, a reserved opcode, a segment that runs past the
/// data, a first segment that is not discrete and an indirect segment inside an indirect copy
/// are errors.
pub(super) fn expand_segmented(items: &[u16], wide: bool, count: usize) -> Result<Vec<u16>, String> {
    let mut out = Vec::with_capacity(count);
    // Each segment read, copies included, spends one: with zero-length segments, indirect copies
    // could otherwise make a small table cost quadratic time.
    let mut budget = count + items.len();
    let mut at = 0;
    // The last item may be padding to an even length (8-bit items in an OW element).
    while at + 1 < items.len() && out.len() < count {
        at = segment(items, wide, at, &mut out, count, &mut budget, false)?;
    }
    if out.len() < count {
        return Err(format!("its segments expand to {} entries; the descriptor says {count}", out.len()));
    }
    out.truncate(count);
    Ok(out)
}

/// Expands the segment at item `at` onto `out`; the item after it.
fn segment(
    items: &[u16],
    wide: bool,
    at: usize,
    out: &mut Vec<u16>,
    count: usize,
    budget: &mut usize,
    copying: bool,
) -> Result<usize, String> {
    if *budget == 0 {
        return Err("more segments than its entries and items could need".into());
    }
    *budget -= 1;
    let past = |what: &str| format!("{what} segment at item {at} runs past the {} items of the data", items.len());
    let (opcode, length) = match items.get(at..at + 2) {
        Some(&[op, len]) => (op, len as usize),
        _ => return Err(past("a")),
    };
    match opcode {
        DISCRETE => {
            let values = items.get(at + 2..at + 2 + length).ok_or_else(|| past("a discrete"))?;
            let room = count.saturating_sub(out.len());
            out.extend_from_slice(&values[..length.min(room)]);
            Ok(at + 2 + length)
        }
        LINEAR => {
            let y1 = *items.get(at + 2).ok_or_else(|| past("a linear"))?;
            let y0 = *out.last().ok_or("the first segment is linear; it needs an entry before it")?;
            let (y0, y1) = (y0 as i64, y1 as i64);
            let n = length as i64;
            // Entry k of n (1..=n) is y0 + (y1 - y0) k / n, rounded half to even as numpy does.
            for k in 1..=n.min((count - out.len()) as i64) {
                out.push(round_half_even(y0 * n + (y1 - y0) * k, n) as u16);
            }
            Ok(at + 3)
        }
        INDIRECT if copying => Err(format!("an indirect segment at item {at} inside an indirect copy")),
        INDIRECT => {
            if out.is_empty() {
                return Err("the first segment is indirect; it needs segments before it".into());
            }
            // The 32-bit offset: two 16-bit items, or four 8-bit ones, least significant first.
            let (n, bits) = if wide { (2, 16) } else { (4, 8) };
            let parts = items.get(at + 2..at + 2 + n).ok_or_else(|| past("an indirect"))?;
            let mut from = parts.iter().rev().fold(0usize, |a, &p| (a << bits) | p as usize);
            for _ in 0..length {
                if out.len() >= count {
                    break;
                }
                from = segment(items, wide, from, out, count, budget, true)?;
            }
            Ok(at + 2 + n)
        }
        op => Err(format!("segment opcode {op} at item {at}; expected 0 (discrete), 1 (linear) or 2 (indirect)")),
    }
}

/// `num / den` (den > 0) rounded to the nearest integer, halves to the even one.
fn round_half_even(num: i64, den: i64) -> i64 {
    let (q, r) = (num.div_euclid(den), num.rem_euclid(den));
    match (2 * r).cmp(&den) {
        std::cmp::Ordering::Less => q,
        std::cmp::Ordering::Greater => q + 1,
        std::cmp::Ordering::Equal => q + (q & 1),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discrete_linear_and_indirect_segments() {
        // 0,1,2 discrete; linear to 8 over 3 (4, 6, 8); copy both segments (from item 0).
        let items = [0, 3, 0, 1, 2, 1, 3, 8, 2, 2, 0, 0];
        assert_eq!(expand_segmented(&items, true, 12).unwrap(), [0, 1, 2, 4, 6, 8, 0, 1, 2, 4, 6, 8]);
        // Kept to the descriptor's count; a trailing padding item is ignored.
        assert_eq!(expand_segmented(&[0, 4, 9, 8, 7, 6, 0], true, 3).unwrap(), [9, 8, 7]);
        // Halves round to even: 0 -> 1 over 2 gives 0.5 -> 0, then 1; 1 -> 2 over 2 gives 1.5 -> 2.
        assert_eq!(expand_segmented(&[0, 1, 0, 1, 2, 1, 1, 2, 2], true, 5).unwrap(), [0, 0, 1, 2, 2]);
        assert_eq!(round_half_even(-5, 2), -2);
        // 8-bit items: the offset of an indirect segment is four of them.
        assert_eq!(expand_segmented(&[0, 2, 7, 9, 2, 1, 0, 0, 0, 0], false, 4).unwrap(), [7, 9, 7, 9]);
    }

    #[test]
    fn bad_segments_are_errors() {
        let e = |items: &[u16], count| expand_segmented(items, true, count).unwrap_err();
        assert!(e(&[1, 3, 8], 3).contains("the first segment is linear"));
        assert!(e(&[2, 1, 0, 0], 3).contains("the first segment is indirect"));
        assert!(e(&[0, 9, 1, 2], 9).contains("a discrete segment at item 0 runs past the 4 items"));
        assert!(e(&[0, 1, 5, 7, 1], 3).contains("segment opcode 7 at item 3"));
        assert_eq!(e(&[0, 2, 5, 6], 3), "its segments expand to 2 entries; the descriptor says 3");
        // An indirect copy of an indirect segment, and one pointing past the data.
        assert!(e(&[0, 1, 5, 2, 1, 3, 0, 2, 1, 3, 0], 9).contains("an indirect segment at item 3 inside an indirect copy"));
        assert!(e(&[0, 1, 5, 2, 1, 0xFFFF, 0], 9).contains("runs past"));
        // Zero-length segments copied over and over end on the budget, not in a long loop.
        let mut items = vec![0u16, 1, 5];
        items.extend([0, 0].repeat(1000));
        items.extend([2, 1000, 3, 0].repeat(1000));
        assert!(e(&items, 65536).contains("more segments than"));
    }
}
