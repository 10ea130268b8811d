"""UTC timestamps as recordings and their callers write them (ISO-8601)."""

from __future__ import annotations

from datetime import datetime, timezone


def parse_utc(text: str) -> datetime:
    """An ISO-8601 timestamp as an aware UTC datetime.

    Parameters
    ----------
    text : str
        E.g. ``2024-03-01T12:00:00.5Z``, ``2024-03-01 12:00:00+01:00`` or
        ``2024-03-01T12:00:00`` (naive: taken as UTC).

    Returns
    -------
    datetime

    Raises
    ------
    ValueError
        If ``text`` is not such a timestamp.
    """
    s = text.strip()
    if s[-1:] in ("Z", "z"):
        s = s[:-1] + "+00:00"
    dt = datetime.fromisoformat(s)
    if dt.tzinfo is None:
        return dt.replace(tzinfo=timezone.utc)
    return dt.astimezone(timezone.utc)


__all__ = ["parse_utc"]
