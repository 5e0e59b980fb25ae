"""The cycle-braking study with the pneumatic brake (ltd run cycle-braking --brake
pneumatic: 212 vehicles, a 50 kPa application on a descent, 250 s) at IDAS's BDF orders 5
and 2 and at 100x tighter tolerances: the energy balance error of each run
(components.train.energy.balance_error), its steps and CPU time.

Usage: PYTHONPATH=. python benchmarks/bdf_order_energy.py  (writes
benchmarks/results/bdf_order_energy.json; docs/validation.md, "Cycle braking with the
pneumatic brake", quotes it).  Measurement only.
"""
import json
import os
import time

import numpy as np
from ltdmodel.components.train.energy import balance_error, energy_MJ
from ltdmodel.studies import cycle_braking as cb
from ltdmodel.studies.rigs import DT, TOLERANCES

import ltdmodel as ltd

train = cb.build("wedge", "softplus", "pneumatic")
model = ltd.compile(train)
t = np.linspace(0.0, cb.T_END, int(round(cb.T_END / DT)) + 1)
tight = {k: v / 100 for k, v in TOLERANCES.items()}
rows = []
for label, o in (("order 5", {**TOLERANCES, "max_multistep_order": 5}),
                 ("order 2", {**TOLERANCES, "max_multistep_order": 2}),
                 ("reference", {**tight, "max_multistep_order": 5})):
    c0 = time.process_time()
    res = ltd.simulate(model, t, **o)
    e = energy_MJ(res)
    rows.append({"run": label, "options": o, "energy_balance_error": balance_error(e),
                 "energy_MJ": e, "steps": int(res.stats["nsteps"]),
                 "cpu_s": time.process_time() - c0,
                 "load": os.getloadavg()[0]})
    print(label, rows[-1]["energy_balance_error"], rows[-1]["steps"], rows[-1]["cpu_s"],
          flush=True)
json.dump({"rows": rows}, open("benchmarks/results/bdf_order_energy.json", "w"), indent=1)
