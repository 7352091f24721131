"""AddHardwareArm: pa10vel added to a builder from a scenario's
``!HardwareArm``."""

from pydrake.lcm import DrakeLcm

from pa10drake.hardware.pa10vel import Pa10Hardware
from pa10drake.ports import ArmPorts
from pa10drake.scenario import ScenarioField


def AddHardwareArm(builder, config, lcm=None) -> ArmPorts:
    """Adds pa10vel for ``config`` (a HardwareArm: its LCM, command period
    and wait for the driver), on ``lcm`` (a DrakeLcm) if given, else one of
    the config's URL; returns its ports (the measured angles serve the
    kinematics and the display alike)."""
    with ScenarioField("arm"):
        arm = builder.AddSystem(Pa10Hardware(
            lcm=lcm if lcm is not None else DrakeLcm(config.lcm),
            command_period=config.command_period,
            wait_timeout=config.wait_timeout))
    th = arm.GetOutputPort("th")
    return ArmPorts(arm, arm.GetInputPort("vel"), th, th)
