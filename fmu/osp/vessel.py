"""A vessel for the crane at sea in the OSP: a rigid deck in heave and roll on linear
springs and dampers, loaded by the crane's craneForce and craneMoment (the vessel's
axes, the moment about the crane's base point at `mount_y`, `mount_z` on the
centreline), giving knuckle's baseMotion inputs vesselPosition, vesselVelocity and
vesselAcceleration (x forward, y to port, z up; surge, sway, pitch and yaw held at 0).

    m z'' + c_z z' + k_z z = F_z            (heave of the origin)
    I p'' + c_p p' + k_p p = M_x + y F_z - z F_y   (roll about the origin)

integrated by the exact discretisation of each step's linear system with the crane's
load held (the matrix exponential), so that it is stable at any step. Build it with
`pythonfmu build -f vessel.py` (pythonfmu 0.7.0), which writes Vessel.fmu.
"""

import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class Vessel(Fmi2Slave):
    author = "knuckle"
    description = "a heave-and-roll deck on springs and dampers, loaded by a crane"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.mass = 2000.0
        self.heave_stiffness = 60000.0
        self.heave_damping = 15000.0
        self.roll_inertia = 800.0
        self.roll_stiffness = 20000.0
        self.roll_damping = 6000.0
        self.mount_y = 0.0
        self.mount_z = 0.0
        for name in ["mass", "heave_stiffness", "heave_damping", "roll_inertia", "roll_stiffness", "roll_damping", "mount_y", "mount_z"]:
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.force = [0.0, 0.0, 0.0]
        self.moment = [0.0, 0.0, 0.0]
        for i in range(3):
            self.register_variable(Real(f"craneForce[{i + 1}]", causality=Fmi2Causality.input, getter=self._get(self.force, i), setter=self._set(self.force, i)))
            self.register_variable(Real(f"craneMoment[{i + 1}]", causality=Fmi2Causality.input, getter=self._get(self.moment, i), setter=self._set(self.moment, i)))
        self.position = [0.0] * 6
        self.velocity = [0.0] * 6
        self.acceleration = [0.0] * 6
        for name, values in [("vesselPosition", self.position), ("vesselVelocity", self.velocity), ("vesselAcceleration", self.acceleration)]:
            for i in range(6):
                self.register_variable(Real(f"{name}[{i + 1}]", causality=Fmi2Causality.output, initial="calculated", getter=self._get(values, i)))

    @staticmethod
    def _get(values, i):
        return lambda: values[i]

    @staticmethod
    def _set(values, i):
        def setter(v):
            values[i] = v

        return setter

    def _advance(self, j, inertia, damping, stiffness, load, h):
        """Exact step of inertia x'' + damping x' + stiffness x = load, the load held."""
        x, v = self.position[j], self.velocity[j]
        rest = load / stiffness
        y = x - rest
        w0 = math.sqrt(stiffness / inertia)
        zeta = damping / (2.0 * math.sqrt(stiffness * inertia))
        if zeta >= 1.0:
            raise ValueError("this vessel is built underdamped")
        wd = w0 * math.sqrt(1.0 - zeta * zeta)
        decay = math.exp(-zeta * w0 * h)
        c, s = math.cos(wd * h), math.sin(wd * h)
        y1 = decay * (y * (c + zeta * w0 / wd * s) + v / wd * s)
        v1 = decay * (v * (c - zeta * w0 / wd * s) - y * w0 * w0 / wd * s)
        self.position[j] = rest + y1
        self.velocity[j] = v1
        self.acceleration[j] = (load - damping * v1 - stiffness * self.position[j]) / inertia

    def do_step(self, current_time, step_size):
        fy, fz = self.force[1], self.force[2]
        roll_moment = self.moment[0] + self.mount_y * fz - self.mount_z * fy
        self._advance(2, self.mass, self.heave_damping, self.heave_stiffness, fz, step_size)
        self._advance(3, self.roll_inertia, self.roll_damping, self.roll_stiffness, roll_moment, step_size)
        return True
