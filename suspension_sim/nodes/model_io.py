"""
The plant node's messages for its model: what it reads and publishes, per model.

The quarter car (:class:`QuarterCarIO`) keeps the graph's messages of before: its state
(``topics.STATE_CHANNELS``), one WrenchStamped force in and out, one road track. Any other
model (:class:`ModelIO`, the half car) publishes its state with its own channels
(:attr:`~suspension_sim.models.base.VehicleModel.CHANNELS`), takes one command per actuator
in one ``sensor_msgs/JointState`` on ``topics.FORCES`` (``name`` = its actuators) and
publishes the forces applied likewise on ``topics.APPLIED_FORCES``; its road chunks carry
one joint per track (:attr:`~suspension_sim.models.base.VehicleModel.TRACKS`). The body
IMU carries the first comfort channel (the half car's heave acceleration at the centre of
gravity).
"""

from __future__ import annotations

from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState
from suspension_msgs_py import topics
from suspension_msgs_py.road_layout import RoadChunk
from suspension_msgs_py.ros import convert
from suspension_sim.models.base import VehicleModel
from suspension_sim.plant import QuarterCarModel


class QuarterCarIO:
    """The quarter car's messages, as the graph has always had them."""

    MODEL: type[VehicleModel] = QuarterCarModel
    FORCE_TYPE = WrenchStamped
    #: The road track the quarter car's wheel runs on (its model's one ``TRACKS`` entry).
    TRACK = QuarterCarModel.TRACKS[0].name

    def __init__(self) -> None:
        self.force_topic, self.applied_topic = topics.force_topics(1)

    def state_msg(self, sample, ns: int, reuse):
        return convert.state_msg(sample, ns, reuse)

    def imu_msg(self, sample, ns: int):
        return convert.imu_msg(sample, ns)

    def applied_msg(self, force, ns: int, reuse):
        return convert.force_msg(force, ns, reuse)

    def force_from_msg(self, msg) -> tuple:
        """Return ``(stamp_ns, force)`` of a command."""
        return convert.force_from_msg(msg)

    def road_of(self, chunk: RoadChunk) -> tuple:
        """Return ``(heights, velocities)`` of the chunk for the plant's stepper."""
        return chunk.track(self.TRACK)


class ModelIO(QuarterCarIO):
    """The messages of a model with several actuators or tracks (see the module)."""

    FORCE_TYPE = JointState

    def __init__(self, model: type[VehicleModel]) -> None:
        self.MODEL = model
        self.force_topic, self.applied_topic = topics.force_topics(len(model.ACTUATORS))
        self._imu = model.CHANNELS.index(model.COMFORT_CHANNELS[0])

    def state_msg(self, sample, ns: int, reuse):
        return convert.channels_msg(self.MODEL.CHANNELS, sample.values, ns, reuse)

    def imu_msg(self, sample, ns: int):
        return convert.vertical_imu_msg(sample.values[self._imu], ns)

    def applied_msg(self, force, ns: int, reuse):
        return convert.channels_msg(self.MODEL.ACTUATORS, force, ns, reuse)

    def force_from_msg(self, msg) -> tuple:
        """Return ``(stamp_ns, forces)``; a ValueError when it names other actuators."""
        return (convert.stamp_ns(msg.header.stamp),
                tuple(convert.channel_values(msg, self.MODEL.ACTUATORS)))

    def road_of(self, chunk: RoadChunk) -> tuple:
        """Return every track's ``(heights, velocities)``, in the model's track order."""
        tracks = [chunk.track(track.name) for track in self.MODEL.TRACKS]
        return tuple(h for h, _ in tracks), tuple(v for _, v in tracks)


def model_io(model: type[VehicleModel]) -> QuarterCarIO:
    """Return the plant's messages for ``model``."""
    return QuarterCarIO() if model is QuarterCarModel else ModelIO(model)
