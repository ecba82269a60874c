"""A set-point source for the OSP case: `setPoint` is `value` from `start` [s] on, 0 before.

Build it with `pythonfmu build -f setpoint_source.py` (pythonfmu 0.7.0), which writes
SetPointSource.fmu; put it beside knuckle.fmu and OspSystemStructure.xml.
"""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class SetPointSource(Fmi2Slave):
    author = "knuckle"
    description = "a step set-point: value from start on"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.start = 0.5
        self.value = 1.0
        self.setPoint = 0.0
        self.register_variable(Real("start", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Real("value", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Real("setPoint", causality=Fmi2Causality.output, initial="exact"))

    def do_step(self, current_time, step_size):
        self.setPoint = self.value if current_time + step_size >= self.start else 0.0
        return True
