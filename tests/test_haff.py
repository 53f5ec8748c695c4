"""Haff's law and the Enskog frequency in a cooling gas (CI-sized run of experiments/haff.py)."""

import numpy as np

from experiments import haff


def test_cooling_gas_follows_haff_and_enskog(tmp_path):
    numbers = haff.run(tmp_path, quick=True)["0.90"]
    assert numbers["collision_times"] > 7.5
    # 3 % on the energy (issue 2); the ensemble noise in E(t)/E(0) is well below that at N = 2 x 1000
    assert numbers["max_energy_error"] < 0.03
    # total collisions against the Enskog integral: 5 %, Poisson error ~ 1/sqrt(C) ~ 1 % here
    assert abs(numbers["collision_ratio"] - 1) < 0.05
    # each of 8 windows: 5 % plus 3 Poisson standard deviations of a window
    window_sd = np.sqrt(8 / numbers["collisions_total"])
    assert numbers["frequency_ratio_max_deviation"] < 0.05 + 3 * window_sd
    # eq 4.14 as printed (1/2 for 1/6) is far from the data; the consistent form is not
    assert abs(numbers["final_thesis_printed_ratio"] / numbers["final_energy_ratio"] - 1) > 0.3
    for name in ("haff.md", "haff.png", "haff.json", "haff_r0.90.h5"):
        assert (tmp_path / name).exists()
