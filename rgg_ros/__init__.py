"""rgg_ros: Diffuser plans refined by Restoration Gap Guidance, served over ROS 2."""
__version__ = "0.1.0"
