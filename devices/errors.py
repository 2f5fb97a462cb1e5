class DeviceError(Exception):
    """A device the user named cannot be used (absent port, missing servo id); str() says which and why."""


class DeviceConfigError(ValueError):
    """An armature file that cannot be used; str() names the file, the channel or key, and why."""

