#!/usr/bin/env python3
"""The FMU tier: hilbridge's vehicles exported as FMI 3.0 co-simulation FMUs, checked and flown by
FMPy (PyPI fmpy), the independent importer.

For every vehicle kind, `hilbridge fmu export` writes an FMU that `fmpy validate` passes and FMPy
flies. The other way round, the UTNRS's FMU behind the cab (`kind = "fmu"`, loaded by hilbridge
with fmi-rs): a native session's recording replayed with the FMU as its vehicle gives every frame
and cycle row bit for bit, a session flown on the FMU replays bit for bit, and an FMU fed a value
past any number fails the vehicle naming the variable while the bridge faults and parks. For scenarios of the UTNRS and of the NPS AUV II, the FMU exported from the scenario, fed
`hilbridge fmu inputs` of the same scenario, reproduces `hilbridge sim run` of it to 1e-9 (they call
the same code in the same order, so the UTNRS agrees bit for bit). A NaN input is refused with
fmi3Error and the variable's name in the log; a tampered token is refused at instantiation.

Usage: scripts/fmu-interop.py HILBRIDGE_BINARY   (libhilbridge_vehicle.so beside it)
"""

import csv
import math
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile

from fmpy import read_csv, read_model_description, simulate_fmu
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

HILBRIDGE = os.path.realpath(sys.argv[1])
ROOT = os.path.dirname(os.path.dirname(os.path.realpath(__file__)))
SCENARIOS = os.path.join(ROOT, "hw-profiles", "scenarios")
STATE = ["north_m", "east_m", "down_m", "roll_rad", "pitch_rad", "yaw_rad",
         "u_m_s", "v_m_s", "w_m_s", "p_rad_s", "q_rad_s", "r_rad_s"]
# A UTNRS scenario's own columns and the FMU's instruments that give them.
UTNRS_INSTRUMENTS = {"depth_ft": "instrument.depth", "heading_deg": "instrument.heading",
                     "speed_through_water_kn": "instrument.speed_through_water",
                     "rudder_angle_deg": "instrument.rudder_angle"}
TOLERANCE = 1e-9
failures = []
passes = []


def check(condition, message):
    print(("ok   " if condition else "FAIL ") + message)
    (passes if condition else failures).append(message)


def hilbridge(*args):
    result = subprocess.run([HILBRIDGE, *args], capture_output=True, text=True)
    if result.returncode != 0:
        raise SystemExit(f"hilbridge {' '.join(args)} failed:\n{result.stderr}")
    return result.stdout


def rows_by_step(path, time_column, step):
    with open(path) as f:
        return {round(float(r[time_column]) / step): r for r in csv.DictReader(f)}


def scenario_against_sim_run(work, name, step, duration, extra):
    scenario = os.path.join(SCENARIOS, name + ".toml")
    fmu = os.path.join(work, name + ".fmu")
    hilbridge("fmu", "export", scenario, "-o", fmu)
    problems = validate_fmu(fmu)
    check(not problems, f"{name}: fmpy validate passes the FMU exported from the scenario {problems or ''}")
    inputs = os.path.join(work, name + "-inputs.csv")
    hilbridge("fmu", "inputs", scenario, "-o", inputs)
    native = os.path.join(work, name + "-native.csv")
    hilbridge("sim", "run", scenario, "-o", native)
    result = simulate_fmu(fmu, fmi_type="CoSimulation", input=read_csv(inputs), output_interval=step,
                          stop_time=duration, output=STATE + list(extra.values()))
    flown = {round(float(t) / step): i for i, t in enumerate(result["time"])}
    worst, where, compared = 0.0, "", 0
    for k, row in rows_by_step(native, "time_s", step).items():
        i = flown[k]
        for column, variable in [(c, c) for c in STATE] + list(extra.items()):
            difference = abs(float(row[column]) - float(result[variable][i]))
            compared += 1
            if not difference <= worst:
                worst, where = difference, f"{variable} at {row['time_s']} s"
    check(worst <= TOLERANCE,
          f"{name}: FMPy flying the FMU reproduces sim run ({compared} values, worst {worst:.3g} at {where or '-'})")
    return worst


def every_kind_flies(work):
    for kind, inputs, moved in [
        ("utnrs", {"throttle.main": 1.0}, "u_m_s"),
        ("standard_equations", {"throttle.main": 1.0}, "u_m_s"),
        ("sub300", {"mode.on": True, "mode.run": True, "joystick.x": 0.8}, "u_m_s"),
        ("bluerov2", {"mode.on": True, "mode.run": True, "joystick.x": 0.8}, "u_m_s"),
    ]:
        fmu = os.path.join(work, kind + ".fmu")
        hilbridge("fmu", "export", kind, "-o", fmu)
        problems = validate_fmu(fmu)
        check(not problems, f"{kind}: fmpy validate passes `hilbridge fmu export {kind}` {problems or ''}")
        result = simulate_fmu(fmu, fmi_type="CoSimulation", start_values=inputs, output_interval=0.1,
                              stop_time=30.0, output=[moved, "cue.specific_force_z"])
        speed = result[moved][-1]
        finite = all(math.isfinite(v) for v in result["cue.specific_force_z"])
        check(speed > 0.1 and finite, f"{kind}: flown ahead by FMPy for 30 s: {moved} = {speed:.3f}, cues finite")


def fmu_behind_the_cab(work):
    fmu = os.path.join(work, "utnrs.fmu")
    profile = os.path.join(work, "utnrs-fmu.toml")
    with open(profile, "w") as f:
        f.write(f'kind = "fmu"\n\n[vehicle]\nname = "the UTNRS as an FMU"\n\n[fmu]\nfile = "{fmu}"\nmap_by_name = true\n')
    native = os.path.join(work, "native-session")
    hilbridge("demo", "--vehicle", "utnrs", "--duration-s", "20", "--quiet", "--record", native)
    said = subprocess.run([HILBRIDGE, "replay", native, "--vehicle", profile], capture_output=True, text=True)
    check(said.returncode == 0 and "every cycle row identical" in said.stdout,
          f"a native UTNRS session replayed with its FMU behind the cab: {said.stdout.strip() or said.stderr.strip()}")
    flown = os.path.join(work, "fmu-session")
    hilbridge("demo", "--vehicle", profile, "--duration-s", "20", "--quiet", "--record", flown)
    said = subprocess.run([HILBRIDGE, "replay", flown], capture_output=True, text=True)
    check(said.returncode == 0 and "every cycle row identical" in said.stdout,
          f"a session flown on the FMU replays bit for bit: {said.stdout.strip() or said.stderr.strip()}")
    bad = os.path.join(work, "bad-fmu.toml")
    with open(bad, "w") as f:
        f.write(f'kind = "fmu"\n\n[vehicle]\nname = "scaled past any number"\n\n[fmu]\nfile = "{fmu}"\n'
                'map_by_name = true\n\n[[fmu.input]]\nvariable = "throttle.main"\nrole = "throttle.main"\n'
                'factor = 1e308\noffset = 1.7e308\n')
    said = subprocess.run([HILBRIDGE, "demo", "--vehicle", bad, "--duration-s", "12"], capture_output=True, text=True)
    out = said.stdout + said.stderr
    named = "input throttle.main would be inf" in out and "the vehicle has failed (the bridge parks)" in out
    check(named and "fault: the vehicle model diverged" in out and "faults 1" in out,
          "an input past any number fails the FMU vehicle by name; the bridge faults and parks")


def refusals(work):
    fmu = os.path.join(work, "utnrs.fmu")
    unpacked = os.path.join(work, "utnrs-unpacked")
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(unpacked)
    description = read_model_description(unpacked)
    refs = {v.name: v.valueReference for v in description.modelVariables}
    messages = []
    slave = FMU3Slave(guid=description.guid, unzipDirectory=unpacked,
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName="trial")
    slave.instantiate(loggingOn=True, logMessage=lambda *args: messages.append(args[-1]))
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    try:
        slave.setFloat64([refs["helm.rudder"]], [float("nan")])
        refused = False
    except Exception:
        refused = True
    said = b" ".join(m if isinstance(m, bytes) else str(m).encode() for m in messages).decode()
    check(refused and "helm.rudder = NaN is not a finite number" in said,
          f"a NaN input is refused with fmi3Error, the log naming it: {said[:120]!r}")
    slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.25)
    depth = slave.getFloat64([refs["down_m"]])[0]
    check(math.isfinite(depth), f"the instance steps on after the refusal (down_m = {depth:.3f})")
    slave.terminate()
    slave.freeInstance()
    tampered = FMU3Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=unpacked,
                         modelIdentifier=description.coSimulation.modelIdentifier, instanceName="tampered")
    messages.clear()
    try:
        tampered.instantiate(loggingOn=True, logMessage=lambda *args: messages.append(args[-1]))
        instantiated = True
    except Exception:
        instantiated = False
    said = b" ".join(m if isinstance(m, bytes) else str(m).encode() for m in messages).decode()
    check(not instantiated and "does not match this FMU's resources" in said,
          f"a token that is not the resources' is refused at instantiation: {said[:100]!r}")


def main():
    work = tempfile.mkdtemp(prefix="hilbridge-fmu-")
    try:
        every_kind_flies(work)
        scenario_against_sim_run(work, "steady-turn", 0.25, 900.0, UTNRS_INSTRUMENTS)
        scenario_against_sim_run(work, "main-ballast-dive", 0.25, 10800.0, UTNRS_INSTRUMENTS)
        scenario_against_sim_run(work, "npsauv-turn", 0.02, 300.0, {})
        scenario_against_sim_run(work, "npsauv-stern-step", 0.02, 150.0, {})
        refusals(work)
        fmu_behind_the_cab(work)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print(f"test result: {'FAILED' if failures else 'ok'}. {len(passes)} passed; {len(failures)} failed")
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
