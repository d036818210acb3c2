"""Writes the segmented PALETTE COLOR files (pydicom 3.0.2, numpy; run here) from sc_palette.dcm
(4 x 4 8-bit pixels 0..15): its tables replaced by Segmented{Red,Green,Blue}PaletteColorLookupTableData
(0028,1221-1223) of 16 entries, first mapped value 0, with discrete (0), linear (1) and indirect (2)
segments (PS3.3 C.7.9.2); an indirect segment's offset counts items from the start of the data.
- sc_palette_segmented.dcm: 16-bit entries, 16-bit items.
  red: discrete 0; linear to 65535 over 7 (9362.14, ... rounded); indirect: both again (from item 0).
  green: discrete 65535; linear to 0 over 15 (halves round to even).
  blue: discrete 16 entries 4000 * k.
- sc_palette_segmented8.dcm: 8-bit entries, so 8-bit items (as pydicom reads them).
  red: discrete 10, 20; linear to 200 over 6; indirect: both again.
  green: discrete 255; linear to 0 over 15.
  blue: discrete 3; linear to 3 over 7 (flat); discrete 8 entries 30 * k.
Prints the colours pydicom's apply_color_lut gives to each of the 16 pixels, for the tests."""
import numpy as np
import pydicom
from pydicom.pixels import apply_color_lut


def write(path, entry_bits, segments):
    ds = pydicom.dcmread("sc_palette.dcm")
    dtype = np.uint8 if entry_bits == 8 else np.uint16
    for k in range(3):
        ds.add_new(0x00281101 + k, "US", [16, 0, entry_bits])
        del ds[0x00281201 + k]
        data = np.asarray(segments[k], dtype=dtype).tobytes()
        if len(data) % 2:
            data += b"\0"
        ds.add_new(0x00281221 + k, "OW", data)
    ds.save_as(path, enforce_file_format=True)
    back = pydicom.dcmread(path)
    rgb = apply_color_lut(back.pixel_array, back)
    print(path, [tuple(int(c) for c in p) for p in rgb.reshape(-1, 3)])


write(
    "sc_palette_segmented.dcm",
    16,
    [
        [0, 1, 0, 1, 7, 65535, 2, 2, 0, 0],
        [0, 1, 65535, 1, 15, 0],
        [0, 16] + [4000 * k for k in range(16)],
    ],
)
write(
    "sc_palette_segmented8.dcm",
    8,
    [
        [0, 2, 10, 20, 1, 6, 200, 2, 2, 0, 0, 0, 0],
        [0, 1, 255, 1, 15, 0],
        [0, 1, 3, 1, 7, 3, 0, 8] + [30 * k for k in range(8)],
    ],
)
