"""The OpenCL device: contexts, their description, and the list of devices.

A :class:`Context` holds one device, its queue and its compiled programs; every compiled function
takes ``context=`` and otherwise uses a default context on the device ``MCT_DEVICE`` chooses.
"""

from __future__ import annotations

from ._core import Context
from ._core import default_context as _c_default_context
from ._core import list_devices as _c_list_devices

__all__ = ["Context", "device_info", "list_devices"]



def device_info(context: Context | None = None) -> dict:
    """Describe the device that the computations run on.

    Parameters
    ----------
    context : Context, optional
        Defaults to the process-wide context (created on first use; the
        environment variable ``MCT_DEVICE`` = ``"platform:device"`` or
        ``"device"`` selects it by name substrings).

    Returns
    -------
    dict
        ``platform``, ``device``, ``version``, ``driver`` (str),
        ``compute_units``, ``global_mem_bytes`` (int), ``is_cpu`` (bool).

    Raises
    ------
    Error
        If no OpenCL device with fp64 can be opened.
    """
    ctx = _c_default_context() if context is None else context
    return ctx.info()


def list_devices() -> list:
    """Every OpenCL device of every platform, including those without fp64.

    Returns
    -------
    list of dict
        One :func:`device_info`-style dict per device.
    """
    return _c_list_devices()
