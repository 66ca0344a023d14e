"""Write one sensor's FRFs as UFF dataset 58 with PyPI pyuff (tests/sensors.rs).

The FRFs are the accelerance of a modal model given on the command line as JSON,
computed here with numpy, independently of the Rust code:
    H_j(f) = sum_k o_k i_kj s^2 / (s^2 + 2 zeta_k w_k s + w_k^2),  s = j 2 pi f
One dataset per bearing input: reference node 1 (pinion) or 2 (gear), directions
1..3 = x, y, z; response node 100, direction 3. Uneven abscissa, so the frequencies
are in the data lines (the mutation test reorders them).

usage: write_uff58.py OUT.uff '{"frequency_hz": [...], "damping_ratio": [...],
        "input_participation": [[6 per mode], ...], "output_participation": [...],
        "f_lo": 20, "f_hi": 11000, "df": 10}'
"""
import json
import sys

import numpy as np
import pyuff

out, spec = sys.argv[1], json.loads(sys.argv[2])
f = np.arange(spec["f_lo"], spec["f_hi"] + spec["df"] / 2, spec["df"], dtype=float)
s = 2j * np.pi * f
h = np.zeros((6, f.size), dtype=complex)
for fk, zk, ik, ok in zip(spec["frequency_hz"], spec["damping_ratio"],
                          spec["input_participation"], spec["output_participation"]):
    w = 2 * np.pi * fk
    mode = s * s / (s * s + 2 * zk * w * s + w * w)
    for j in range(6):
        h[j] += ok * ik[j] * mode
uff = pyuff.UFF(out)
sets = []
for j in range(6):
    sets.append(pyuff.prepare_58(
        binary=0, func_type=4, rsp_node=100, rsp_dir=3,
        ref_node=1 if j < 3 else 2, ref_dir=j % 3 + 1,
        ord_data_type=6, abscissa_spacing=0,
        abscissa_spec_data_type=18, ordinate_spec_data_type=12, orddenom_spec_data_type=13,
        id1=f"accelerance input {j}", x=f, data=h[j]))
uff.write_sets(sets, mode="overwrite")
print(json.dumps({"points": int(f.size)}))
