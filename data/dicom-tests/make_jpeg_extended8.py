"""Writes mr_small_jpeg_extended8.dcm (pydicom 3.0.2, imagecodecs 2026.3.6): MR_small.dcm's
pixels scaled to 8 bits, (v - min) 255 // (max - min), as JPEG Extended (Process 2 & 4,
1.2.840.10008.1.2.4.51) at 8 bits. libjpeg writes 8-bit streams with baseline tables as SOF0; a
baseline stream is a valid extended-sequential one, so its SOF0 marker is rewritten SOF1. Prints
the pixels pydicom (libjpeg) decodes at the positions tests/dicom_forms.rs reads."""
import imagecodecs
import numpy as np
import pydicom
from pydicom.encaps import encapsulate
from pydicom.uid import JPEGExtended12Bit

ds = pydicom.dcmread("MR_small.dcm")
a = ds.pixel_array.astype(np.int32)
a8 = ((a - a.min()) * 255 // (a.max() - a.min())).astype(np.uint8)
stream = bytearray(imagecodecs.jpeg8_encode(a8, level=90))
sof = stream.find(b"\xff\xc0")
assert sof > 0 and stream.find(b"\xff\xc1") < 0
stream[sof + 1] = 0xC1
ds.PixelData = encapsulate([bytes(stream)])
ds["PixelData"].VR = "OB"
ds["PixelData"].is_undefined_length = True
ds.BitsAllocated, ds.BitsStored, ds.HighBit, ds.PixelRepresentation = 8, 8, 7, 0
ds.file_meta.TransferSyntaxUID = JPEGExtended12Bit  # 1.2.840.10008.1.2.4.51
ds.save_as("mr_small_jpeg_extended8.dcm", enforce_file_format=True)
back = pydicom.dcmread("mr_small_jpeg_extended8.dcm").pixel_array
print("max error against the 8-bit pixels:", int(np.abs(back.astype(int) - a8).max()))
print({(x, y): int(back[y, x]) for (x, y) in [(0, 0), (10, 20), (32, 32), (63, 40)]})
