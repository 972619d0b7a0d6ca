"""A controller FMU (pythonfmu) whose names are not the convention's (AoA, de_cmd, ...):
flown through tests/fmu/renamed.toml. It holds the trim it is given as parameters, so its
elevator command is the trim's on every step (tests/tests/fmu.rs)."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

OUT = ["de_cmd", "da_cmd", "dr_cmd"]
TRIM = ["de_trim", "da_trim", "dr_trim"]


class RenamedController(Fmi2Slave):
    description = "holds the trim; names of its own"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.AoA = 0.0
        self.register_variable(Real("AoA", causality=Fmi2Causality.input))
        for t, c in zip(TRIM, OUT):
            setattr(self, t, 0.0)
            setattr(self, c, 0.0)
            self.register_variable(Real(t, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.tunable))
            self.register_variable(Real(c, causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        for t, c in zip(TRIM, OUT):
            setattr(self, c, getattr(self, t))
        return True
