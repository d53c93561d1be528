"""The one exception type the NatNet codec raises."""

from __future__ import annotations


class NatNetError(ValueError):
    """A NatNet packet that cannot be decoded (or a message that cannot be encoded).

    The text names the message, the NatNet version it was read as and the byte offset (counted
    from the start of the UDP payload, header included) where decoding stopped.
    """

    def __init__(
        self,
        problem: str,
        *,
        message: str = 'packet',
        version: str | None = None,
        offset: int | None = None,
    ) -> None:
        self.problem = problem
        self.message = message
        self.version = version
        self.offset = offset
        where = message if version is None else f'{message} (NatNet {version})'
        at = '' if offset is None else f' at byte {offset}'
        super().__init__(f'{where}: {problem}{at}')
