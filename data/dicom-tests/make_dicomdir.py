"""Writes the DICOMDIR test set of issue 26 (pydicom 3, numpy; run here): dicomdir/DICOMDIR and
the files it references, written by pydicom's FileSet in its own layout (nested folders, uppercase
IDs: PT000000/ST000000/SE00000k/IM00000n).

One patient, one study, two CT series of int16 images, PixelSpacing 0.5 \\ 0.75:
- UID ...9.1, SeriesNumber 1, "axial", 16 x 16 x 5, slices at z = 0, 2, 4, 6, 8, pixel value
  100 * slice + row * 16 + column;
- UID ...9.2, SeriesNumber 2, "coronal", 16 x 16 x 3, at z = 0, 3, 6, value 1000 + 100 * slice +
  row * 16 + column.
The instances are added out of slice order (so the loader must sort them by position). Run again,
it writes the same bytes."""
import os
import shutil

import numpy as np
from pydicom.dataset import Dataset, FileMetaDataset
from pydicom.fileset import FileSet
from pydicom.uid import CTImageStorage, ExplicitVRLittleEndian

ROOT = "1.2.826.0.1.3680043.8.498.7726.9."


def image(uid, number, description, z, k, base):
    meta = FileMetaDataset()
    meta.MediaStorageSOPClassUID = CTImageStorage
    meta.MediaStorageSOPInstanceUID = f"{ROOT}3.{number}.{k}"
    meta.TransferSyntaxUID = ExplicitVRLittleEndian
    ds = Dataset()
    ds.file_meta = meta
    ds.SOPClassUID = CTImageStorage
    ds.SOPInstanceUID = meta.MediaStorageSOPInstanceUID
    ds.PatientName = "DICOMDIR^Test"
    ds.PatientID = "volwb-dicomdir"
    ds.StudyInstanceUID = ROOT + "0"
    ds.StudyDate = "20261224"
    ds.StudyTime = "120000"
    ds.StudyID = "1"
    ds.AccessionNumber = ""
    ds.Modality = "CT"
    ds.SeriesInstanceUID = uid
    ds.SeriesNumber = number
    ds.SeriesDescription = description
    ds.InstanceNumber = k + 1
    ds.ImagePositionPatient = [0.0, 0.0, float(z)]
    ds.ImageOrientationPatient = [1, 0, 0, 0, 1, 0]
    ds.PixelSpacing = [0.5, 0.75]
    ds.SliceThickness = 1
    ds.Rows = ds.Columns = 16
    ds.SamplesPerPixel = 1
    ds.PhotometricInterpretation = "MONOCHROME2"
    ds.BitsAllocated = 16
    ds.BitsStored = 16
    ds.HighBit = 15
    ds.PixelRepresentation = 1
    ds.RescaleSlope = 1
    ds.RescaleIntercept = 0
    ds.PixelData = (base + 100 * k + np.arange(16 * 16)).astype(np.int16).tobytes()
    return ds


fs = FileSet()
fs.UID = ROOT + "5"  # the DICOMDIR's own instance UID; random by default
for k in [3, 0, 4, 1, 2]:
    fs.add(image(ROOT + "1", 1, "axial", 2 * k, k, 0))
for k in [2, 0, 1]:
    fs.add(image(ROOT + "2", 2, "coronal", 3 * k, k, 1000))
shutil.rmtree("dicomdir", ignore_errors=True)
fs.write("dicomdir")
for top, _, files in sorted(os.walk("dicomdir")):
    for f in sorted(files):
        print(os.path.join(top, f), os.path.getsize(os.path.join(top, f)))
