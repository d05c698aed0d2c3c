"""PyBullet worlds and motion: collision checking, IK, RRT-Connect, samplers, streams.

Each :class:`World` owns its own PyBullet client (DIRECT mode); nothing here touches the
implicit global client. Numpy does the kinematics in batches; PyBullet holds the geometry.
"""

from .collision import CollisionChecker
from .geometry import Pose
from .robot import Robot
from .world import Camera, Part, World

__all__ = ["Camera", "CollisionChecker", "Part", "Pose", "Robot", "World"]
