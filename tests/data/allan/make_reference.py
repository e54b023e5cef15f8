#!/usr/bin/env python3
"""Regenerate the allantools reference for the `allan` test (src/allan/mod.rs).

    python3 -m venv /tmp/allanvenv && /tmp/allanvenv/bin/pip install allantools numpy
    /tmp/allanvenv/bin/python tests/data/allan/make_reference.py

Writes, next to this script:
- samples.txt: 24000 samples at 100 Hz, one a line — white noise (σ 1) + a random walk
  (step 0.01) + a first-order Gauss–Markov term (σ 0.5, correlation 2 s), seeded;
- oadev_allantools.csv: tau_s,oadev,n — allantools.oadev() of those samples as
  frequency-type data at octave τ (m = 1, 2, 4, … ≤ 24000/8), with the clusters counted.

The Rust test reads samples.txt itself, so both sides see the same decimal text and the same
f64 values; the written precision of the samples does not enter the comparison.
"""
import pathlib

import allantools
import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
RATE_HZ = 100.0
N = 24000

rng = np.random.default_rng(20240612)
white = rng.standard_normal(N)
walk = np.cumsum(0.01 * rng.standard_normal(N))
a = np.exp(-1.0 / (RATE_HZ * 2.0))
gm = np.empty(N)
x = 0.5 * rng.standard_normal()
for i in range(N):
    x = a * x + 0.5 * np.sqrt(1 - a * a) * rng.standard_normal()
    gm[i] = x
samples = white + walk + gm + 3.0  # an offset, as a sensor's bias: the deviation ignores it

path = HERE / "samples.txt"
path.write_text("".join(f"{v:.9e}\n" for v in samples))
data = np.loadtxt(path)  # exactly what the Rust test reads

m = [1 << k for k in range(32) if (1 << k) <= N // 8]
taus = np.array(m) / RATE_HZ
t, dev, _err, n = allantools.oadev(data, rate=RATE_HZ, data_type="freq", taus=taus)
with open(HERE / "oadev_allantools.csv", "w") as f:
    f.write(f"# allantools {allantools.__version__}, numpy {np.__version__}: oadev(samples.txt, "
            f"rate={RATE_HZ}, data_type='freq', taus=octave); see make_reference.py\n")
    f.write("tau_s,oadev,n\n")
    for ti, di, ni in zip(t, dev, n):
        f.write(f"{float(ti)!r},{float(di)!r},{int(ni)}\n")
print(f"wrote {path} ({path.stat().st_size} bytes) and oadev_allantools.csv ({len(t)} τ)")
