"""FMPy, an FMI importer the testbench did not write, checks the exported benchmark FMU:
validate_fmu finds no problem, the modelDescription names the units, and a simulation under a
recorded command sequence writes the outputs at every communication point.

    python fmpy_check.py FMU COMMANDS_CSV OUTPUTS_CSV

COMMANDS_CSV: `time_s,u_n` rows at every 1 ms step; OUTPUTS_CSV gets
`time_s,x1,x2,v1,v2,force` with 17 significant digits.
"""
import sys

import numpy as np
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

fmu, commands, outputs = sys.argv[1:4]
problems = validate_fmu(fmu)
if problems:
    sys.exit("FMPy validate_fmu: " + "; ".join(problems))
md = read_model_description(fmu)
assert md.fmiVersion == "3.0", md.fmiVersion
assert md.coSimulation is not None and md.modelExchange is None
units = {v.name: v.declaredType.unit for v in md.modelVariables if v.declaredType is not None}
expected = {"u": "N", "x1": "m", "x2": "m", "v1": "m/s", "v2": "m/s", "force": "N", "k": "N/m",
            "m1": "kg", "m2": "kg", "lag_bandwidth": "rad/s", "impulse_m2": "N.s", "step": "s"}
for name, unit in expected.items():
    assert units.get(name) == unit, f"{name}: unit {units.get(name)!r}, expected {unit!r}"

data = np.loadtxt(commands, delimiter=",", skiprows=1)
signal = np.array([tuple(r) for r in data], dtype=[("time", np.float64), ("u", np.float64)])
stop = float(data[-1, 0])
result = simulate_fmu(
    fmu,
    start_time=0.0,
    stop_time=stop,
    step_size=0.001,
    output_interval=0.001,
    input=signal,
    start_values={"k": 1.0, "m1": 1.0, "m2": 1.0, "lag_bandwidth": 40.0, "saturation": 1.0,
                  "impulse_m2": 1.0, "step": 0.001},
    output=["x1", "x2", "v1", "v2", "force"],
)
with open(outputs, "w") as f:
    f.write("time_s,x1,x2,v1,v2,force\n")
    for row in result:
        f.write(",".join(f"{float(v):.17g}" for v in row) + "\n")
print(f"FMPy: valid, units named, {len(result)} rows")
