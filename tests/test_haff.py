"""Haff's law and the Enskog frequency in a cooling gas: the thesis's ch. 4 scene, N = 2 x 1000."""

import numpy as np

import granjax
from granjax import theory
from granjax.analysis.observables import haff_comparison
from granjax.studies.sweep import rate_trend


def test_cooling_gas_follows_haff_and_enskog(tmp_path):
    base = granjax.demo_scene()
    p = base.particles
    f0 = float(theory.enskog_frequency(base.number_density, p.radius, p.temperature, p.volume_fraction))
    scene = base.replace(integration={"duration": 8.0 / f0, "equilibration": 0.25, "record_every": 250,
                                      "records_per_block": 40},
                         ensemble={"members": 2})
    records = granjax.run(scene, tmp_path / "haff.h5")
    cooling = haff_comparison(scene, records)
    assert cooling["collision_times"][-1] > 7.5
    # 3 % on the energy; the ensemble noise in E(t)/E(0) is well below that at N = 2 x 1000
    assert np.max(np.abs(cooling["energy_ratio"] / cooling["haff_ratio"] - 1)) < 0.03
    # total collisions against the Enskog integral: 5 %, Poisson error ~ 1/sqrt(C) ~ 1 % here
    assert abs(cooling["collision_ratio"] - 1) < 0.05
    # each of 8 windows: 5 % plus 3 Poisson standard deviations of a window
    window_sd = np.sqrt(8 / cooling["collisions_total"])
    assert np.max(np.abs(cooling["frequency"] / cooling["enskog"] - 1)) < 0.05 + 3 * window_sd
    # eq 4.14 as printed (1/2 for 1/6) is far from the data; the consistent form is not
    assert abs(cooling["thesis_printed_ratio"][-1] / cooling["energy_ratio"][-1] - 1) > 0.3
    # the collision rate's trend between the run's halves (the sweeps' stationarity test): Haff's
    # f = f0/(1 + t/tau) gives each half the share ln(1 + (t_end - t_start)/(tau + t_start)) of a
    # member's count C, a trend of about -3.7 standard errors here; about it the Poisson trend has
    # standard deviation 1, so each member lies within 3 of it
    counts = records["collisions"]
    middle = (counts.shape[1] - 1) // 2
    tau = float(theory.haff_time_scale(f0, scene.contact.restitution))
    t0, tm, tm2, te = (records.time[i] for i in (0, middle, -1 - middle, -1))
    share = np.log1p(np.array([tm - t0, te - tm2]) / (tau + np.array([t0, tm2])))
    for member, trend in enumerate(rate_trend(counts)):
        counted = counts[member, middle] - counts[member, 0] + counts[member, -1] - counts[member, -1 - middle]
        expected = counted * (share[1] - share[0]) / share.sum() / np.sqrt(counted)
        assert expected < -2.0 and abs(trend - expected) < 3.0, (trend, expected)
