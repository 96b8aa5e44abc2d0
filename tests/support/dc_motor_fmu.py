"""A plant the testbench did not write: a DC motor turning an inertia (voltage in, shaft angle
out), as an FMI 2.0 co-simulation FMU made with pythonfmu. tests/fmu_plant.rs builds it with
`pythonfmu build` and closes a PID loop around it. The parameters fail_at_s, nan_at_s and
sleep_s make it misbehave on purpose (an exception in doStep, NaN outputs, a slow doStep).

    J theta'' = K i - b theta',   L i' = V - R i - K theta'
"""
import math
import time

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class DcMotor(Fmi2Slave):
    author = "acc-hil testbench tests"
    description = "DC motor with an inertia load: voltage in (V), shaft angle (rad) and speed (rad/s) out"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.voltage = 0.0
        self.angle = 0.0
        self.speed = 0.0
        self.current = 0.0
        self.inertia = 0.01      # kg m^2
        self.friction = 0.001    # N m s/rad
        self.motor_constant = 0.05  # N m/A = V s/rad
        self.resistance = 1.0    # ohm
        self.inductance = 0.001  # H
        self.fail_at_s = -1.0
        self.nan_at_s = -1.0
        self.sleep_s = 0.0
        self.register_variable(Real("voltage", causality=Fmi2Causality.input))
        for name in ("angle", "speed", "current"):
            self.register_variable(Real(name, causality=Fmi2Causality.output))
        for name in ("inertia", "friction", "motor_constant", "resistance", "inductance",
                     "fail_at_s", "nan_at_s", "sleep_s"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.tunable))

    def do_step(self, current_time, step_size):
        if 0.0 <= self.fail_at_s <= current_time:
            raise RuntimeError(f"the motor burnt out at t = {current_time} s (fail_at_s)")
        if self.sleep_s > 0.0:
            time.sleep(self.sleep_s)
        # the electrical time constant L/R = 1 ms: 20 explicit Euler substeps per step
        n = 20
        h = step_size / n
        for _ in range(n):
            di = (self.voltage - self.resistance * self.current - self.motor_constant * self.speed) / self.inductance
            dw = (self.motor_constant * self.current - self.friction * self.speed) / self.inertia
            self.current += h * di
            self.angle += h * self.speed
            self.speed += h * dw
        if 0.0 <= self.nan_at_s <= current_time:
            self.angle = math.nan
        return True
