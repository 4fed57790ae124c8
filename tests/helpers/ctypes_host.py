"""A host written with ctypes and the standard library only, run in an isolated interpreter."""

import json
import subprocess
import sys

# A minimal FMI 2.0 host in ctypes, standard library only. It runs under `python -I -S`: no
# site-packages (so neither fmpy, numpy, pythonfmu nor this project, which is pip-installed in
# editable mode here, can be imported), no PYTHONPATH, cwd outside the repository. The FMUs
# must bring everything they import. It also shows what a C host has to do.
HOST = r'''
import ctypes, json, math, os, sys, tempfile, zipfile
import xml.etree.ElementTree as ET

LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)
ALLOCATE = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_size_t, ctypes.c_size_t)
FREE = ctypes.CFUNCTYPE(None, ctypes.c_void_p)
FINISHED = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_int)


class Callbacks(ctypes.Structure):
    _fields_ = [("logger", LOGGER), ("allocateMemory", ALLOCATE), ("freeMemory", FREE),
                ("stepFinished", FINISHED), ("componentEnvironment", ctypes.c_void_p)]


class FMU:
    def __init__(self, path, instance):
        self.dir = tempfile.mkdtemp()
        zipfile.ZipFile(path).extractall(self.dir)
        root = ET.parse(os.path.join(self.dir, "modelDescription.xml")).getroot()
        self.vars = {v.get("name"): (int(v.get("valueReference")), v[0].tag) for v in root.iter("ScalarVariable")}
        ident = root.find("CoSimulation").get("modelIdentifier")
        self.lib = ctypes.CDLL(os.path.join(self.dir, "binaries", "linux64", ident + ".so"))
        self.messages = []
        self.cb = Callbacks(LOGGER(lambda env, name, status, cat, msg: self.messages.append((status, msg.decode()))),
                            ALLOCATE(lambda n, size: None), FREE(lambda p: None), FINISHED(lambda env, s: None), None)
        self.lib.fmi2Instantiate.restype = ctypes.c_void_p
        self.args = (instance.encode(), root.get("guid").encode(), ("file://" + self.dir + "/resources").encode())
        self.instantiate()

    def instantiate(self):
        self.c = ctypes.c_void_p(self.lib.fmi2Instantiate(self.args[0], 1, self.args[1], self.args[2],
                                                          ctypes.byref(self.cb), 0, 1))
        assert self.c.value, self.messages

    def call(self, name, *args):
        return getattr(self.lib, name)(self.c, *args)

    def setup(self, t0=0.0):
        return self.call("fmi2SetupExperiment", 0, ctypes.c_double(0.0), ctypes.c_double(t0), 0, ctypes.c_double(0.0))

    def init(self, **params):
        statuses = [self.setup(), self.call("fmi2EnterInitializationMode")]
        statuses += [self.set(name, value) for name, value in params.items()]
        return max(statuses)

    def set(self, name, value):
        vr, kind = self.vars[name]
        vrs = (ctypes.c_uint * 1)(vr)
        if kind == "Real":
            return self.call("fmi2SetReal", vrs, 1, (ctypes.c_double * 1)(value))
        if kind == "Boolean":
            return self.call("fmi2SetBoolean", vrs, 1, (ctypes.c_int * 1)(int(value)))
        return self.call("fmi2SetString", vrs, 1, (ctypes.c_char_p * 1)(value.encode()))

    def get(self, *names):
        vrs = (ctypes.c_uint * len(names))(*(self.vars[n][0] for n in names))
        values = (ctypes.c_double * len(names))()
        status = self.call("fmi2GetReal", vrs, len(names), values)
        assert status == 0, (status, self.messages)
        return list(values)

    def step(self, t, h):
        return self.call("fmi2DoStep", ctypes.c_double(t), ctypes.c_double(h), 1)

    def errors(self):
        return [m for s, m in self.messages if s >= 3]
'''


def run_host(script, args, cwd, timeout=120):
    """Run a host script in an isolated interpreter; returns (returncode, stdout, stderr)."""
    out = subprocess.run([sys.executable, "-I", "-S", "-c", script, json.dumps(args)], cwd=cwd,
                         capture_output=True, text=True, timeout=timeout, env={"PATH": "/usr/bin:/bin"})
    return out.returncode, out.stdout, out.stderr
