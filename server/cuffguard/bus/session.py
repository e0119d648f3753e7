"""Old name of :mod:`cuffguard.bus.connection` (a Zenoh "session" is a *connection* in CuffGuard).

Kept only so branches written before the rename still import; new code uses ``bus.connection``.
"""

from cuffguard.bus.connection import (  # noqa: F401
    DEFAULT_ENDPOINT,
    MODES,
    BusConfig,
    add_bus_arguments,
    config_from_args,
)
from cuffguard.bus.connection import open_connection as open_session  # noqa: F401
