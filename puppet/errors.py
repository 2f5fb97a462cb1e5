"""User errors: a bad argument, file or port. The command prints them as one line
and exits with status 2; everything else is a bug and keeps its traceback."""


class UserError(Exception):
    """A problem the user can fix; str() is the whole message."""


def user_error_types() -> tuple[type[BaseException], ...]:
    """Every exception class the packages raise for bad user input."""
    from devices.errors import DeviceConfigError, DeviceError
    from rig.errors import CharacterError
    from takes.errors import TakeError

    return (UserError, CharacterError, DeviceConfigError, DeviceError, TakeError)
