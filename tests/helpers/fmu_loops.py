"""Closed loops of the controller and plant FMUs through fmpy, and the library loop they must equal."""

from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

from wmr_ismc import controller, plant

H_NS = 1_000_000  # libcosim keeps time in integer nanoseconds: 1 ms


def times(n, h_ns=H_NS):
    """(t_k, h_k) as libcosim computes them: t_k = k h_ns / 1e9, h_k = t_{k+1} - t_k."""
    return [((k * h_ns) / 1e9, ((k + 1) * h_ns) / 1e9 - (k * h_ns) / 1e9) for k in range(n)]


def library_loop(n, jacobi, controller_params=None, plant_params=None):
    """Rows (pose.x, pose.y, pose.theta, velocity.v, velocity.w, tau.right, tau.left) at t_1..t_n.

    The controller samples the plant at t_0 first; then per step the plant integrates with the
    controller's last command and the controller samples the plant at t_{k+1} (Gauss-Seidel,
    plant first: zero-delay sampled loop) or at t_k (Jacobi, as libcosim: one step old).
    """
    robot, law = plant.Robot(plant_params), controller.make_controller(controller_params)
    y = robot.outputs()
    law.sample(0.0, *y[:7])
    rows = []
    for t, h in times(n):
        old = y
        robot.step(t, h, law.tau_r, law.tau_l)
        y = robot.outputs()
        law.sample(t + h, *(old if jacobi else y)[:7])
        rows.append(y[:5] + (law.tau_r, law.tau_l))
    return rows


class Slave:
    """An fmpy FMU2Slave with name-based access; ``unzipped`` is shared by instances."""

    def __init__(self, path, unzipped, name, logging_on=False):
        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.type = {v.name: v.type for v in md.modelVariables}
        self.outputs = [v.name for v in md.modelVariables if v.causality == "output"]
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(loggingOn=logging_on)

    def set(self, **values):
        for name, value in values.items():
            name = name.replace("__", ".")
            getattr(self.fmu, f"set{self.type[name]}")([self.vr[name]], [value])

    def get(self, *names):
        return [getattr(self.fmu, f"get{self.type[n]}")([self.vr[n]])[0] for n in names]

    def init(self, **params):
        self.fmu.setupExperiment(startTime=0.0)
        self.set(**params)
        self.fmu.enterInitializationMode()

    def free(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


PLANT_TO_CONTROLLER = [s.name for s in controller.INPUTS[:controller.sampled.N_MEASURED]]  # not desired.*
STATE_NAMES = ["pose.x", "pose.y", "pose.theta", "velocity.v", "velocity.w"]


def fmpy_loop(ctrl, robot, steps, start=0, record=None):
    """Gauss-Seidel loop (plant first) over ``steps`` from step index ``start``; returns rows."""
    rows = []
    for t, h in steps[start:]:
        robot.set(**dict(zip(["tau.right", "tau.left"], ctrl.get("tau.right", "tau.left"))))
        robot.fmu.doStep(t, h)
        y = robot.get(*PLANT_TO_CONTROLLER)
        ctrl.set(**dict(zip(PLANT_TO_CONTROLLER, y)))
        ctrl.fmu.doStep(t, h)
        rows.append(tuple(y[:5]) + tuple(ctrl.get("tau.right", "tau.left")))
    return rows


def start_loop(fmu_paths, unzipped, suffix="", controller_params=None, plant_params=None):
    ctrl = Slave(fmu_paths["controller"], unzipped["controller"], "controller" + suffix)
    robot = Slave(fmu_paths["plant"], unzipped["plant"], "plant" + suffix)
    robot.init(**(plant_params or {}))
    ctrl.init(**(controller_params or {}))
    robot.fmu.exitInitializationMode()
    ctrl.set(**dict(zip(PLANT_TO_CONTROLLER, robot.get(*PLANT_TO_CONTROLLER))))
    ctrl.fmu.exitInitializationMode()
    return ctrl, robot
