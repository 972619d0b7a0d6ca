"""A controller FMU (pythonfmu) that holds the trim and fails its step at 1 s: the host
must end the run naming fmi2DoStep and the status it returned (tests/tests/fmu.rs)."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

COMMANDS = ["throttle", "elevator_deg", "aileron_deg", "rudder_deg"]
TRIM = ["throttle_trim", "elevator_trim_deg", "aileron_trim_deg", "rudder_trim_deg"]


class FailingController(Fmi2Slave):
    description = "holds the trim, fails at t = 1 s"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.alpha_rad = 0.0
        self.register_variable(Real("alpha_rad", causality=Fmi2Causality.input))
        for t, c in zip(TRIM, COMMANDS):
            setattr(self, t, 0.0)
            setattr(self, c, 0.0)
            self.register_variable(Real(t, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.tunable))
            self.register_variable(Real(c, causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        for t, c in zip(TRIM, COMMANDS):
            setattr(self, c, getattr(self, t))
        return current_time < 1.0
