"""pa10vel: the real PA10 through its driver process, over LCM."""

import functools
import secrets

from pydrake.common.value import AbstractValue
from pydrake.lcm import DrakeLcm
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.lcm import (
    LcmInterfaceSystem, LcmPublisherSystem, LcmSubscriberSystem,
    SerializerInterface)

from pa10drake.driver.driver import COMMAND_CHANNEL, STATUS_CHANNEL
from pa10drake.lcmtypes import lcmt_pa10_command, lcmt_pa10_status
from pa10drake.scenario import DEFAULT_LCM_URL
from pa10drake.hardware.command_sender import Pa10CommandSender
from pa10drake.hardware.status_receiver import Pa10StatusReceiver


@functools.cache
def _shared(lcm_type):
    """``lcm_type`` whose instances are copied by sharing them."""
    return type(lcm_type.__name__, (lcm_type,), {
        "__slots__": (), "__module__": __name__,
        "__deepcopy__": lambda self, memo: self,
        "__doc__": f"A decoded {lcm_type.__name__}, never changed: a copy "
                   f"is the same object."})


class SharedMessageSerializer(SerializerInterface):
    """Decodes Python ``lcm_type`` messages for an LcmSubscriberSystem into
    values that are copied by sharing, not by ``copy.deepcopy``.

    pydrake holds a Python message in a Context as a Python object and
    copies it with ``copy.deepcopy`` wherever Drake copies a value: the
    subscriber's update copies its state in and out, its output port copies
    the message out, about 60 µs for an lcmt_pa10_status at every message
    (docs/benchmarks.md). A decoded message is never changed (its arrays
    are tuples), so here every copy is the message itself: instances of a
    subclass of ``lcm_type`` (``isinstance`` holds, every field reads the
    same) whose ``__deepcopy__`` returns them. Do not assign to a field of
    a message read from the port: every copy would see it.
    """

    def __init__(self, lcm_type):
        SerializerInterface.__init__(self)
        self._lcm_type = lcm_type
        self._shared_type = _shared(lcm_type)

    def __repr__(self):
        return f"SharedMessageSerializer({self._lcm_type.__name__})"

    def CreateDefaultValue(self):
        return AbstractValue.Make(self._shared_type())

    def Deserialize(self, buffer, abstract_value):
        message = self._lcm_type.decode(buffer)
        message.__class__ = self._shared_type
        abstract_value.set_value(message)

    def Serialize(self, abstract_value):
        return abstract_value.get_value().encode()


class Pa10Hardware(Diagram):
    """Sends joint velocities to the PA10 driver and reads the angles back.

    .. pydrake_system::

        name: pa10vel
        input_ports:
        - vel
        output_ports:
        - th
        - ready
        - scaled
        - driver_state

    Drake's pattern for real arms: this diagram only talks LCM; the driver
    process (``pa10drake driver``) owns the 1 ms loop and all safety.
    Inside: an LcmInterfaceSystem (polled at every simulator step, so status
    is drained at least every ``poll_period`` = 1 ms), a subscriber to
    ``PA10_STATUS`` (messages decoded by SharedMessageSerializer) that on
    ``Simulator.Initialize()`` waits up to ``wait_timeout`` seconds for the
    first status (else RuntimeError), the status receiver (``th``: latched
    measured angles; the driver's speed limits; readiness: ``ready`` is 1
    while commands go out), the command
    sender (checks ``vel`` against the driver's limits, zero unless ready;
    ``scaled`` is 1 when ``vel`` was scaled into them) and a publisher of
    ``PA10_COMMAND`` every ``command_period`` (default 5 ms).
    ``driver_state`` is the receiver's [fresh, state, fault code].

    Pass ``lcm`` (a DrakeLcm) to share one LCM instance, or ``lcm_url``
    (default ttl=0: nothing leaves the host).
    """

    def __init__(self, *, lcm_url=DEFAULT_LCM_URL, lcm=None,
                 command_period=0.005, poll_period=1e-3, stale_after=0.05,
                 wait_timeout=5.0, session_id=None):
        super().__init__()
        if not command_period > 0:
            raise ValueError(f"pa10vel: command_period must be > 0, got "
                             f"{command_period}")
        if not wait_timeout > 0:
            raise ValueError(f"pa10vel: wait_timeout must be > 0, got "
                             f"{wait_timeout}")
        self._lcm = lcm if lcm is not None else DrakeLcm(lcm_url)
        self._session_id = (session_id if session_id is not None
                            else 1 + secrets.randbelow(2 ** 62))
        builder = DiagramBuilder()
        interface = builder.AddNamedSystem(
            "lcm", LcmInterfaceSystem(self._lcm))
        subscriber = builder.AddNamedSystem(
            "status_subscriber", LcmSubscriberSystem(
                STATUS_CHANNEL, SharedMessageSerializer(lcmt_pa10_status),
                interface,
                wait_for_message_on_initialization_timeout=wait_timeout))
        receiver = builder.AddSystem(Pa10StatusReceiver(
            session_id=self._session_id, poll_period=poll_period,
            stale_after=stale_after))
        sender = builder.AddSystem(Pa10CommandSender(
            session_id=self._session_id, period=command_period))
        publisher = builder.AddNamedSystem(
            "command_publisher", LcmPublisherSystem.Make(
                COMMAND_CHANNEL, lcmt_pa10_command, interface,
                use_cpp_serializer=False, publish_period=command_period))
        builder.Connect(subscriber.get_output_port(),
                        receiver.GetInputPort("status"))
        builder.Connect(receiver.GetOutputPort("velocity_limit"),
                        sender.GetInputPort("velocity_limit"))
        builder.Connect(receiver.GetOutputPort("ready"),
                        sender.GetInputPort("ready"))
        builder.Connect(sender.GetOutputPort("command"),
                        publisher.get_input_port())
        builder.ExportInput(sender.GetInputPort("vel"), "vel")
        builder.ExportOutput(receiver.GetOutputPort("th"), "th")
        builder.ExportOutput(receiver.GetOutputPort("ready"), "ready")
        builder.ExportOutput(sender.GetOutputPort("scaled"), "scaled")
        builder.ExportOutput(receiver.GetOutputPort("driver_state"),
                             "driver_state")
        builder.BuildInto(self)
        self.set_name("pa10vel")
        self._receiver = receiver
        self._sender = sender

    def lcm(self) -> DrakeLcm:
        return self._lcm

    def driver_message(self, context) -> str:
        """The ``message`` of the driver's latest status (why it faulted or
        refused), in this diagram's ``context``."""
        receiver_context = self.GetSubsystemContext(self._receiver, context)
        return self._receiver.GetInputPort("status").Eval(
            receiver_context).message

    def session_id(self) -> int:
        return self._session_id
