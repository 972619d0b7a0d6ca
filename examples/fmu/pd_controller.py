"""The PD controller of examples/python/pd_controller.py as a co-simulation FMU, written
with pythonfmu (a third-party FMU exporter): the kind of controller FMU a Simulink or
OpenModelica user brings, with the names of the FMU controller convention (docs/wire.md,
"A controller FMU").

    pythonfmu build -f examples/fmu/pd_controller.py --dest out/
    hil sim --scenario case1 --controller fmu:out/PdController.fmu

Inputs: the measurement and the scenario's reference (step commands); outputs: the four
commands; parameters: the trim commands, which the host sets from its trim.
"""
import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

DEG = 180.0 / math.pi

MEASURED = ["vt_ft_s", "alpha_rad", "beta_rad", "phi_rad", "theta_rad", "psi_rad",
            "p_rad_s", "q_rad_s", "r_rad_s", "altitude_ft"]
REFERENCE = ["alpha_ref_rad", "beta_ref_rad", "phi_ref_rad"]
COMMANDS = ["throttle", "elevator_deg", "aileron_deg", "rudder_deg"]
TRIM = ["throttle_trim", "elevator_trim_deg", "aileron_trim_deg", "rudder_trim_deg"]

# The gains of examples/python/pd_controller.py.
K_ALPHA, K_Q = 4.0, 2.0
K_PHI, K_P = 2.5, 0.6
K_BETA, K_R = 3.0, 1.0
KI_ALPHA, KI_PHI = 8.0, 0.3
LIMITS = [(0.0, 1.0), (-25.0, 25.0), (-21.5, 21.5), (-30.0, 30.0)]


class PdController(Fmi2Slave):
    author = "hil examples"
    description = "PD + integral on alpha and bank, yaw damper; hil's FMU controller convention"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in MEASURED + REFERENCE + COMMANDS + TRIM:
            setattr(self, name, 0.0)
        self.vt_ft_s = 500.0
        self.integral_alpha = 0.0
        self.integral_phi = 0.0
        for name in MEASURED + REFERENCE:
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        for name in TRIM:
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.tunable))
        for name in COMMANDS:
            self.register_variable(Real(name, causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        e_alpha = (self.alpha_rad - self.alpha_ref_rad) * DEG
        e_phi = (self.phi_rad - self.phi_ref_rad) * DEG
        self.integral_alpha += e_alpha * step_size
        self.integral_phi += e_phi * step_size
        u = [
            self.throttle_trim,
            self.elevator_trim_deg + K_ALPHA * e_alpha + KI_ALPHA * self.integral_alpha
            + K_Q * self.q_rad_s * DEG,
            self.aileron_trim_deg + K_PHI * e_phi + KI_PHI * self.integral_phi
            + K_P * self.p_rad_s * DEG,
            self.rudder_trim_deg - K_BETA * self.beta_rad * DEG + K_R * self.r_rad_s * DEG,
        ]
        u = [min(max(v, lo), hi) for v, (lo, hi) in zip(u, LIMITS)]
        self.throttle, self.elevator_deg, self.aileron_deg, self.rudder_deg = u
        return True
