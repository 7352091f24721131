"""The force loop: the wrist sensor (ft_sensor in simulation, ft_receiver
from LCM on the real arm), its conditioning (ft_cond), the protective stop
(force_stop), the admittance (force_ctrl) and its task frame, press and
slide's path, and the emulated sensor process (`pa10drake ft-sensor`)."""

from pa10drake.force.admittance_controller import AdmittanceController
from pa10drake.force.force_torque_receiver import ForceTorqueReceiver
from pa10drake.force.press_slide import PressAndSlidePath
from pa10drake.force.protective_stop import ProtectiveStop
from pa10drake.force.task_frame import TaskFrameRotation
from pa10drake.force.wrench_conditioner import WrenchConditioner
from pa10drake.force.wrench_sensor import WrenchSensor

__all__ = [
    "AdmittanceController", "ForceTorqueReceiver", "PressAndSlidePath",
    "ProtectiveStop", "TaskFrameRotation", "WrenchConditioner", "WrenchSensor",
]
