"""knuckle.fmu in FMPy and libcosim (run by fmu/tests/python.rs, which builds the FMU and
the reference run of lab test 1 and sets KNUCKLE_FMU, KNUCKLE_REFERENCE, KNUCKLE_WORK and
KNUCKLE_OSP_CASE)."""

import ctypes
import math
import os
import pathlib
import shutil
import subprocess
import sys

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.validation import validate_fmu

FMU = os.environ["KNUCKLE_FMU"]
WORK = pathlib.Path(os.environ["KNUCKLE_WORK"])
OSP_CASE = pathlib.Path(os.environ["KNUCKLE_OSP_CASE"])
MD = read_model_description(FMU)
VR = {v.name: v.valueReference for v in MD.modelVariables}
UNZIPPED = extract(FMU)

# The 34 common and co-simulation functions of FMI 2.0.
FMI2_FUNCTIONS = """fmi2GetTypesPlatform fmi2GetVersion fmi2SetDebugLogging fmi2Instantiate fmi2FreeInstance
fmi2SetupExperiment fmi2EnterInitializationMode fmi2ExitInitializationMode fmi2Terminate fmi2Reset
fmi2GetReal fmi2GetInteger fmi2GetBoolean fmi2GetString fmi2SetReal fmi2SetInteger fmi2SetBoolean
fmi2SetString fmi2GetFMUstate fmi2SetFMUstate fmi2FreeFMUstate fmi2SerializedFMUstateSize
fmi2SerializeFMUstate fmi2DeSerializeFMUstate fmi2GetDirectionalDerivative fmi2SetRealInputDerivatives
fmi2GetRealOutputDerivatives fmi2DoStep fmi2CancelStep fmi2GetStatus fmi2GetRealStatus
fmi2GetIntegerStatus fmi2GetBooleanStatus fmi2GetStringStatus""".split()


def reference():
    """Lab test 1 as `knuckle simulate` runs it: header values and (t, theta2, stop) rows."""
    path = os.environ["KNUCKLE_REFERENCE"]
    with open(path) as f:
        words = f.readline().split()
    head = {words[i]: words[i + 1] for i in range(1, len(words) - 1, 2) if words[i] != "q0"}
    q0 = [float(w) for w in words[words.index("q0") + 1 : words.index("q0") + 4]]
    rows = np.loadtxt(path, comments="#")
    return head, q0, rows


HEAD, Q0, REF = reference()
START = {
    "configuration": HEAD["configuration"],
    "m0": float(HEAD["m0"]),
    "input_theta1_init": Q0[0],
    "input_theta2_init": Q0[1],
    "input_theta3_init": Q0[2],
}
TRIP = float(HEAD["trip"])


class Logged:
    """A slave whose log messages are kept: (status, message)."""

    def __init__(self, name="crane", guid=None):
        self.messages = []

        def logger(env, instance, status, category, message):
            self.messages.append((status, message.decode()))

        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self.fmu = FMU2Slave(
            guid=guid or MD.guid, unzipDirectory=UNZIPPED, modelIdentifier="knuckle", instanceName=name
        )

    def start(self, values=START, step_inputs=None):
        f = self.fmu
        f.instantiate(callbacks=self.callbacks)
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        set_values(f, values)
        f.exitInitializationMode()
        return f


def set_values(f, values):
    for name, value in values.items():
        if isinstance(value, str):
            f.setString([VR[name]], [value])
        else:
            f.setReal([VR[name]], [value])


OUTPUTS = ["state[1]", "state[2]", "state[3]", "stateRate[2]", "motorCurrent[2]", "craneForce[3]", "craneMoment[1]"]


def run_steps(f, t0, t1, h, outputs=OUTPUTS, inputs=None):
    """Steps f from t0 to t1 by h, recording the outputs after each step."""
    rows = []
    vrs = [VR[o] for o in outputs]
    n = int(round((t1 - t0) / h))
    for i in range(n):
        t = t0 + i * h
        if inputs:
            for name, value in inputs(t).items():
                f.setReal([VR[name]], [value])
        f.doStep(t, h)
        rows.append(f.getReal(vrs))
    return np.array(rows)


def test_the_library_exports_every_fmi2_function():
    lib = ctypes.CDLL(os.path.join(UNZIPPED, "binaries", "linux64", "knuckle.so"))
    missing = [n for n in FMI2_FUNCTIONS if not hasattr(lib, n)]
    assert len(FMI2_FUNCTIONS) == 34
    assert missing == []


def test_fmpy_validate_finds_no_problem():
    assert validate_fmu(FMU) == []
    cli = subprocess.run([os.path.join(os.path.dirname(sys.executable), "fmpy"), "validate", FMU], capture_output=True, text=True)
    assert cli.returncode == 0, cli.stdout + cli.stderr


def test_lab_test_1_in_fmpy_equals_knuckle_simulate():
    inputs = np.array([(0.0, 1.0)], dtype=[("time", float), ("craneSetPoint1[2]", float)])
    r = simulate_fmu(
        FMU,
        stop_time=TRIP + 0.05,
        step_size=1e-3,
        output_interval=1e-3,
        start_values=START,
        input=inputs,
        output=["state[2]", "stopHigh[1]"],
    )
    tripped = r["time"][np.argmax(r["stopHigh[1]"])]
    assert r["stopHigh[1]"].any()
    # The FMU sees the trip at the first communication point after it.
    assert TRIP <= tripped + 1e-9 and tripped - TRIP <= 1e-3, (tripped, TRIP)
    # theta2 against the reference at the same instants, up to the trip.
    ref_t, ref_q = REF[:, 0], REF[:, 1]
    t = r["time"][r["time"] <= TRIP]
    idx = np.searchsorted(ref_t, t - 1e-9)
    assert np.max(np.abs(ref_t[idx] - t)) < 1e-9, "the reference is sampled every millisecond"
    dq = np.abs(np.interp(t, r["time"], r["state[2]"]) - ref_q[idx])
    assert math.degrees(dq.max()) < 0.01, math.degrees(dq.max())


def test_reset_then_the_same_run_gives_identical_outputs():
    s = Logged()
    f = s.start()
    lift = lambda t: {"craneSetPoint1[2]": 1.0, "craneSetPoint1[3]": -0.5 if t > 0.5 else 0.0}
    first = run_steps(f, 0.0, 1.5, 1e-3, inputs=lift)
    f.reset()
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    set_values(f, START)
    f.exitInitializationMode()
    second = run_steps(f, 0.0, 1.5, 1e-3, inputs=lift)
    assert first.shape == (1500, len(OUTPUTS))
    assert np.array_equal(first, second)
    assert first[-1, 1] > first[0, 1], "the lower arm rose"
    f.terminate()
    f.freeInstance()


def test_get_and_set_fmu_state_repeat_bit_for_bit_and_serialize():
    s = Logged()
    f = s.start()
    lift = lambda t: {"craneSetPoint1[2]": 1.0}
    run_steps(f, 0.0, 2.0, 1e-3, inputs=lift)
    state = f.getFMUState()
    on = run_steps(f, 2.0, 3.0, 1e-3, inputs=lift)
    f.setFMUState(state)
    again = run_steps(f, 2.0, 3.0, 1e-3, inputs=lift)
    assert np.array_equal(on, again)
    data = f.serializeFMUState(state)
    assert len(data) > 100
    restored = f.deSerializeFMUstate(data)
    f.setFMUState(restored)
    third = run_steps(f, 2.0, 3.0, 1e-3, inputs=lift)
    assert np.array_equal(on, third)
    # A corrupted state is refused with its reason.
    with pytest.raises(FMICallException):
        f.deSerializeFMUstate(bytes(data[:40]))
    assert any("truncated" in m for _, m in s.messages), s.messages
    f.freeFMUState(state)
    f.freeFMUState(restored)
    f.terminate()
    f.freeInstance()


def fmpy_end_state(t_end):
    f = Logged().start()
    end = run_steps(f, 0.0, t_end, 1e-3, inputs=lambda t: {"craneSetPoint1[2]": 1.0})[-1]
    f.terminate()
    f.freeInstance()
    return end


def libcosim():
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.WARNING)


def test_libcosim_alone_gives_the_same_end_state_as_fmpy():
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    libcosim()
    execution = CosimExecution.from_step_size(step_size=1_000_000)
    crane = execution.add_local_slave(CosimLocalSlave(fmu_path=FMU, instance_name="crane"))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    for name, value in START.items():
        if isinstance(value, str):
            execution.string_initial_value(crane, VR[name], value)
        else:
            execution.real_initial_value(crane, VR[name], value)
    execution.real_initial_value(crane, VR["craneSetPoint1[2]"], 1.0)
    assert execution.simulate_until(target_time=2_000_000_000)
    got = observer.last_real_values(crane, [VR[o] for o in OUTPUTS])
    want = fmpy_end_state(2.0)
    assert np.allclose(got, want, rtol=1e-9, atol=1e-9), (got, want)


def test_the_osp_case_runs_with_a_set_point_source_and_the_crane_follows_it():
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    libcosim()
    case = WORK / "osp-case"
    shutil.rmtree(case, ignore_errors=True)
    shutil.copytree(OSP_CASE, case)
    shutil.copy(FMU, case / "knuckle.fmu")
    built = subprocess.run(
        [sys.executable, "-m", "pythonfmu", "build", "-f", "setpoint_source.py"],
        cwd=case,
        capture_output=True,
        text=True,
    )
    assert built.returncode == 0, built.stdout + built.stderr
    assert (case / "SetPointSource.fmu").exists()
    execution = CosimExecution.from_osp_config_file(osp_path=str(case))
    crane = execution.slave_index_from_instance_name("crane")
    source = execution.slave_index_from_instance_name("source")
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    names = {v.name.decode() if isinstance(v.name, bytes) else v.name: v.reference for v in execution.slave_variables(crane)}
    watch = [names["state[2]"], names["motorCurrent[2]"], names["craneSetPoint1[2]"]]
    assert execution.simulate_until(target_time=400_000_000)
    before = observer.last_real_values(crane, watch)
    assert before[2] == 0.0, "the source holds 0 before 0.5 s"
    assert execution.simulate_until(target_time=2_500_000_000)
    after = observer.last_real_values(crane, watch)
    assert after[2] == 1.0, "the crane's input is the source's output"
    assert after[0] > before[0] + 0.01, (before, after)
    # As FMPy with the same set-point step at 0.5 s.
    f = Logged().start()
    want = run_steps(f, 0.0, 2.5, 1e-3, inputs=lambda t: {"craneSetPoint1[2]": 1.0 if t >= 0.5 - 1e-9 else 0.0})[-1]
    assert abs(after[0] - want[1]) < 1e-9, (after[0], want[1])


def test_a_vessel_and_the_crane_coupled_both_ways_in_libcosim_settle_where_their_loads_balance():
    """A pythonfmu vessel (fmu/osp/vessel.py: heave and roll on springs and dampers)
    moves the crane's deck (baseMotion = inputs) and takes its craneForce and
    craneMoment back, at 1 ms in libcosim. At rest the deck has sunk by the crane's
    weight over the heave stiffness and heeled by the crane's moment about the vessel's
    origin over the roll stiffness, and the crane's force is its weight in the heeled
    deck's axes."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    libcosim()
    case = WORK / "vessel-case"
    shutil.rmtree(case, ignore_errors=True)
    case.mkdir(parents=True)
    shutil.copy(OSP_CASE / "vessel.py", case / "vessel.py")
    built = subprocess.run(
        [sys.executable, "-m", "pythonfmu", "build", "-f", "vessel.py"], cwd=case, capture_output=True, text=True
    )
    assert built.returncode == 0, built.stdout + built.stderr
    vessel_fmu = case / "Vessel.fmu"
    vessel_md = read_model_description(str(vessel_fmu))
    vessel_vr = {v.name: v.valueReference for v in vessel_md.modelVariables}
    execution = CosimExecution.from_step_size(step_size=1_000_000)
    crane = execution.add_local_slave(CosimLocalSlave(fmu_path=FMU, instance_name="crane"))
    vessel = execution.add_local_slave(CosimLocalSlave(fmu_path=str(vessel_fmu), instance_name="vessel"))
    mount_z = 0.06
    pose = {"input_theta1_init": 0.0, "input_theta2_init": 1.5132, "input_theta3_init": -0.5341, "configuration": "long", "m0": 16.0}
    for name, value in pose.items():
        if isinstance(value, str):
            execution.string_initial_value(crane, VR[name], value)
        else:
            execution.real_initial_value(crane, VR[name], value)
    execution.string_initial_value(crane, VR["baseMotion"], "inputs")
    execution.real_initial_value(crane, VR["mountPosition[3]"], mount_z)
    execution.real_initial_value(vessel, vessel_vr["mount_z"], mount_z)
    for kind in ["vesselPosition", "vesselVelocity", "vesselAcceleration"]:
        for i in range(1, 7):
            execution.connect_real_variables(vessel, vessel_vr[f"{kind}[{i}]"], crane, VR[f"{kind}[{i}]"])
    for kind in ["craneForce", "craneMoment"]:
        for i in range(1, 4):
            execution.connect_real_variables(crane, VR[f"{kind}[{i}]"], vessel, vessel_vr[f"{kind}[{i}]"])
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    assert execution.simulate_until(target_time=12_000_000_000)
    heave, roll = observer.last_real_values(vessel, [vessel_vr["vesselPosition[3]"], vessel_vr["vesselPosition[4]"]])
    force = observer.last_real_values(crane, [VR[f"craneForce[{i}]"] for i in range(1, 4)])
    moment = observer.last_real_values(crane, [VR[f"craneMoment[{i}]"] for i in range(1, 4)])
    print("heave", heave, "roll", roll, "force", force, "moment", moment)
    assert abs(heave - force[2] / 60000.0) <= 0.01 * abs(force[2] / 60000.0), (heave, force)
    roll_moment = moment[0] - mount_z * force[1]
    assert abs(roll - roll_moment / 20000.0) <= 0.01 * abs(roll_moment / 20000.0), (roll, moment, force)
    assert roll < -0.01, "the arm to port heels the deck to port"
    # The crane's weight, from the fixed crane at the same pose, in the heeled axes.
    f = Logged().start(values=pose)
    weight = -f.getReal([VR["craneForce[3]"]])[0]
    f.terminate()
    f.freeInstance()
    assert abs(-force[2] * math.cos(roll) - force[1] * math.sin(roll) - weight) <= 1e-3 * weight, (force, weight)


def test_two_instances_in_one_process_run_side_by_side_without_interfering():
    lower = lambda t: {"craneSetPoint1[2]": 1.0}
    upper = lambda t: {"craneSetPoint1[3]": 0.7}
    solo_a = run_steps(Logged("a").start(), 0.0, 1.5, 1e-3, inputs=lower)
    solo_b = run_steps(Logged("b").start(), 0.0, 1.5, 1e-3, inputs=upper)
    a, b = Logged("a").start(), Logged("b").start()
    rows_a, rows_b = [], []
    for i in range(1500):
        rows_a.append(run_steps(a, i * 1e-3, (i + 1) * 1e-3, 1e-3, inputs=lower)[0])
        rows_b.append(run_steps(b, i * 1e-3, (i + 1) * 1e-3, 1e-3, inputs=upper)[0])
    assert np.array_equal(np.array(rows_a), solo_a)
    assert np.array_equal(np.array(rows_b), solo_b)
    assert not np.array_equal(solo_a, solo_b)


def test_a_wrong_guid_gives_no_instance_and_says_why():
    s = Logged(guid="{00000000-0000-0000-0000-000000000000}")
    with pytest.raises(Exception, match="Failed to instantiate"):
        s.fmu.instantiate(callbacks=s.callbacks)
    assert any("GUID" in m for _, m in s.messages), s.messages


def test_bad_use_gives_clear_messages_and_status_codes():
    s = Logged()
    f = s.start()
    # A parameter after initialization.
    with pytest.raises(FMICallException) as e:
        f.setReal([VR["LAGR"]], [20.0])
    assert e.value.status == 3
    assert any("LAGR" in m and "fixed after initialization" in m for _, m in s.messages), s.messages
    # A set-point outside [-1, 1]: clamped, with a warning.
    f.setReal([VR["craneSetPoint1[2]"]], [2.5])
    assert any("clamped to 1" in m for st, m in s.messages if st == 1), s.messages
    assert f.getReal([VR["craneSetPoint1[2]"]])[0] == 1.0
    # Non-positive and non-contiguous steps.
    with pytest.raises(FMICallException):
        f.doStep(0.0, 0.0)
    assert any("not positive" in m for _, m in s.messages)
    f.doStep(0.0, 0.01)
    with pytest.raises(FMICallException):
        f.doStep(0.5, 0.01)
    assert any("contiguous" in m and "t = 0.01 s" in m for _, m in s.messages), s.messages
    f.doStep(0.01, 0.01)
    f.terminate()
    f.freeInstance()
    # A step beyond the stop time given to fmi2SetupExperiment.
    s = Logged()
    f = s.fmu
    f.instantiate(callbacks=s.callbacks)
    f.setupExperiment(startTime=0.0, stopTime=0.05)
    f.enterInitializationMode()
    set_values(f, START)
    f.exitInitializationMode()
    for i in range(5):
        f.doStep(i * 0.01, 0.01)
    with pytest.raises(FMICallException):
        f.doStep(0.05, 0.01)
    assert any("beyond the stop time 0.05 s" in m for _, m in s.messages), s.messages
    f.freeInstance()


def test_an_impossible_parameter_fails_initialization_naming_it():
    s = Logged()
    f = s.fmu
    f.instantiate(callbacks=s.callbacks)
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    set_values(f, dict(START, configuration="medium"))
    with pytest.raises(FMICallException):
        f.exitInitializationMode()
    assert any("medium" in m and "long, short" in m for _, m in s.messages), s.messages
    f.freeInstance()


def test_a_diverging_step_is_an_error_with_the_reason_and_the_time():
    s = Logged()
    # A pull of 1e300 N at the tip: the accelerations overflow.
    f = s.start()
    f.doStep(0.0, 0.01)
    f.setReal([VR["tipForce[3]"]], [-1e300])
    with pytest.raises(FMICallException) as e:
        for i in range(1, 200):
            f.doStep(i * 0.01, 0.01)
    assert e.value.status == 3
    failed = [m for st, m in s.messages if st == 3]
    assert failed and "failed at t =" in failed[-1], s.messages
    # The importer's process lives on; the instance refuses to step until reset.
    with pytest.raises(FMICallException):
        f.doStep(2.0, 0.01)
    f.reset()
    f.freeInstance()
