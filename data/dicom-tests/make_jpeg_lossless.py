"""Writes the JPEG Lossless test files (pydicom 3.0.2, imagecodecs 2026.3.6, whose JPEG encoder
is libjpeg-turbo 3 with its lossless mode): MR_small.dcm's 64x64 16-bit pixels (their bit
patterns, as DICOM stores signed pixels) as mr_small_jpeg_lossless_sv1.dcm (Process 14, first-order
prediction: 1.2.840.10008.1.2.4.70) and mr_small_jpeg_lossless_p14.dcm (Process 14 with predictor
6: 1.2.840.10008.1.2.4.57). Checks each decodes back to MR_small's pixels and prints what
pydicom decodes."""
import imagecodecs
import numpy as np
import pydicom
from pydicom.encaps import encapsulate
from pydicom.uid import JPEGLossless, JPEGLosslessSV1

source = pydicom.dcmread("MR_small.dcm")
pixels = source.pixel_array
stored = np.ascontiguousarray(pixels.view(np.uint16))
for name, syntax, predictor in (("mr_small_jpeg_lossless_sv1.dcm", JPEGLosslessSV1, 1), ("mr_small_jpeg_lossless_p14.dcm", JPEGLossless, 6)):
    stream = imagecodecs.jpeg8_encode(stored, lossless=True, predictor=predictor, bitspersample=16)
    assert b"\xff\xc3" in stream, "no SOF3 marker: not lossless JPEG"
    assert (imagecodecs.jpeg8_decode(stream) == stored).all()
    ds = pydicom.dcmread("MR_small.dcm")
    ds.PixelData = encapsulate([stream])
    ds["PixelData"].VR = "OB"
    ds["PixelData"].is_undefined_length = True
    ds.file_meta.TransferSyntaxUID = syntax
    ds.save_as(name, enforce_file_format=True)
    back = pydicom.dcmread(name)
    print(name, syntax, len(stream), "bytes; pydicom decodes:", bool((back.pixel_array == pixels).all()))
