"""Writes mr_small_htj2k.dcm (pydicom 3.0.2, imagecodecs 2026.3.6, whose HTJ2K encoder is
OpenJPH): MR_small.dcm's 64x64 signed 16-bit pixels as High-Throughput JPEG 2000 Lossless
(1.2.840.10008.1.2.4.201), one fragment. Checks that the codestream decodes back to
MR_small's pixels and prints what pydicom decodes."""
import imagecodecs
import numpy as np
import pydicom
from pydicom.encaps import encapsulate
from pydicom.uid import UID

HTJ2K_LOSSLESS = UID("1.2.840.10008.1.2.4.201")

ds = pydicom.dcmread("MR_small.dcm")
pixels = ds.pixel_array
stream = imagecodecs.htj2k_encode(np.ascontiguousarray(pixels), level=0)
assert b"\xff\x50" in stream[:200], "no CAP marker: not a High-Throughput codestream"
assert (imagecodecs.htj2k_decode(stream) == pixels).all()
ds.PixelData = encapsulate([stream])
ds["PixelData"].VR = "OB"
ds["PixelData"].is_undefined_length = True
ds.file_meta.TransferSyntaxUID = HTJ2K_LOSSLESS
ds.save_as("mr_small_htj2k.dcm", enforce_file_format=True)
back = pydicom.dcmread("mr_small_htj2k.dcm")
print(back.file_meta.TransferSyntaxUID, pixels.dtype, int(pixels.sum()), len(stream), "bytes")
try:
    print("pydicom decodes:", (back.pixel_array == pixels).all())
except Exception as e:  # pydicom's decoders may not know HTJ2K
    print("pydicom does not decode it:", e)
