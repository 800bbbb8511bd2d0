"""A recording stand-in for the part of HOOMD-blue 4's Python API that pucker's exported run.py uses.

HOOMD-blue cannot be installed on the machines that test pucker. This module lets the exported
script run unchanged: every class takes the arguments of its HOOMD-blue 4 namesake (keyword names
and required parameters as in the HOOMD-blue 4 documentation; an unknown or missing argument is
a TypeError, an unknown parameter key a KeyError) and records what it was given. Nothing is
integrated: `Simulation.run` only records its arguments. `LAST` holds the last Simulation that
ran, for the test to inspect.
"""

from types import SimpleNamespace

import gsd.hoomd

LAST = None


class _TypeParameter(dict):
    """`params[type] = dict(...)` with exactly the keys HOOMD-blue requires."""

    def __init__(self, keys):
        super().__init__()
        self._keys = frozenset(keys)

    def __setitem__(self, name, value):
        if set(value) != self._keys:
            raise KeyError(f"parameters {sorted(value)} of {name!r}: HOOMD-blue expects {sorted(self._keys)}")
        super().__setitem__(name, dict(value))


class Harmonic:
    """hoomd.md.bond.Harmonic: U(r) = k/2 (r - r0)^2."""

    def __init__(self):
        self.params = _TypeParameter(["k", "r0"])


class Periodic:
    """hoomd.md.dihedral.Periodic: U(phi) = k/2 (1 + d cos(n phi - phi0))."""

    def __init__(self):
        self.params = _TypeParameter(["k", "d", "n", "phi0"])


class All:
    """hoomd.filter.All."""


class MTTK:
    """hoomd.md.methods.thermostats.MTTK."""

    def __init__(self, kT, tau):
        self.kT, self.tau = kT, tau


class ConstantPressure:
    """hoomd.md.methods.ConstantPressure."""

    def __init__(self, filter, S, tauS, couple, thermostat=None,
                 box_dof=(True, True, True, False, False, False), rescale_all=False, gamma=0.0):
        if couple not in ("none", "xy", "xz", "yz", "xyz"):
            raise ValueError(f"couple = {couple!r}")
        if len(box_dof) != 6:
            raise ValueError("box_dof needs six entries")
        self.filter, self.S, self.tauS, self.couple = filter, S, tauS, couple
        self.thermostat, self.box_dof, self.rescale_all, self.gamma = thermostat, list(box_dof), rescale_all, gamma


class ConstantVolume:
    """hoomd.md.methods.ConstantVolume."""

    def __init__(self, filter, thermostat=None):
        self.filter, self.thermostat = filter, thermostat


class Integrator:
    """hoomd.md.Integrator."""

    def __init__(self, dt, integrate_rotational_dof=False, forces=None, constraints=None, methods=None,
                 rigid=None, half_step_hook=None):
        self.dt, self.forces, self.methods = dt, list(forces or []), list(methods or [])


class ThermodynamicQuantities:
    """hoomd.md.compute.ThermodynamicQuantities."""

    def __init__(self, filter):
        self.filter = filter


class Logger:
    """hoomd.logging.Logger."""

    def __init__(self, categories=None, only_default=True):
        self.categories, self.quantities = categories, []

    def add(self, obj, quantities=None, user_name=None):
        self.quantities.append((obj, list(quantities or [])))


class PeriodicTrigger:
    """hoomd.trigger.Periodic."""

    def __init__(self, period, phase=0):
        self.period, self.phase = period, phase


class GSD:
    """hoomd.write.GSD."""

    def __init__(self, trigger, filename, filter=None, mode="ab", truncate=False, dynamic=None, logger=None):
        if mode not in ("ab", "wb", "xb"):
            raise ValueError(f"mode = {mode!r}")
        self.trigger, self.filename, self.filter, self.mode, self.logger = trigger, filename, filter, mode, logger


class _Operations:
    def __init__(self):
        self.integrator, self.computes, self.writers = None, [], []


class Simulation:
    """hoomd.Simulation: reads the initial GSD frame and records the run."""

    def __init__(self, device, seed=None):
        if seed is not None and not 0 <= seed < 65536:
            raise ValueError(f"seed {seed} is not 16 bits")
        self.device, self.seed, self.operations, self.frame, self.ran = device, seed, _Operations(), None, None

    def create_state_from_gsd(self, filename, frame=-1, domain_decomposition=(None, None, None)):
        with gsd.hoomd.open(filename, "r") as trajectory:
            self.frame = trajectory[frame]
        box = self.frame.configuration.box
        position = self.frame.particles.position
        # HOOMD-blue refuses particles outside the box [-L/2, L/2).
        for axis in range(3):
            if not ((position[:, axis] >= -box[axis] / 2).all() and (position[:, axis] < box[axis] / 2).all()):
                raise RuntimeError(f"particles outside the box along axis {axis}")

    def run(self, steps, write_at_start=False):
        global LAST
        if self.frame is None or self.operations.integrator is None:
            raise RuntimeError("run() needs a state and an integrator")
        self.ran = dict(steps=steps, write_at_start=write_at_start)
        LAST = self


device = SimpleNamespace(auto_select=lambda communicator=None, msg_file=None, notice_level=2: "CPU")
filter = SimpleNamespace(All=All)
trigger = SimpleNamespace(Periodic=PeriodicTrigger)
logging = SimpleNamespace(Logger=Logger)
write = SimpleNamespace(GSD=GSD)
md = SimpleNamespace(
    bond=SimpleNamespace(Harmonic=Harmonic),
    dihedral=SimpleNamespace(Periodic=Periodic),
    methods=SimpleNamespace(
        ConstantPressure=ConstantPressure,
        ConstantVolume=ConstantVolume,
        thermostats=SimpleNamespace(MTTK=MTTK),
    ),
    compute=SimpleNamespace(ThermodynamicQuantities=ThermodynamicQuantities),
    Integrator=Integrator,
)
