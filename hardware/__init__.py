"""Hardware bridge: pose sources and MAVLink setpoints (installed as ``ompl_social.hardware``)."""
