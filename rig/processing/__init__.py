"""A recording into images: dR/R, baselines, the sensor's history, and the comparison.

:mod:`._process` (volts to resistance to dR/R, peaks, images: the seed's R scripts),
:mod:`._analysis` (a recorded scan segmented by its events and processed),
:mod:`._history` (the sensor's history read from a discrete scan and taken out),
:mod:`._daq` (the SI's DAQ recordings, cut by fixed periods) and :mod:`._compare`
(measured against predicted).
"""

from ._analysis import BASELINES, Imaged, ScanImages, process_scan, save_png, write_images
from ._compare import Comparison, compare_images, peaks
from ._daq import DAQLayout, process_daq
from ._history import History, touch_history
from ._process import (
    adc_to_volts,
    assemble,
    continuous_images,
    delta_r,
    lowpass,
    resistance,
    smooth,
    touch_peaks,
)

__all__ = [
    "BASELINES",
    "Comparison",
    "DAQLayout",
    "History",
    "Imaged",
    "ScanImages",
    "adc_to_volts",
    "assemble",
    "compare_images",
    "continuous_images",
    "delta_r",
    "lowpass",
    "peaks",
    "process_daq",
    "process_scan",
    "resistance",
    "save_png",
    "smooth",
    "touch_history",
    "touch_peaks",
    "write_images",
]
