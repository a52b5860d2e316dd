"""The one exception type of the recording package."""

from __future__ import annotations


class RecordingError(ValueError):
    """Bad input to the recorder, or a file that is not a readable fleet-bridge recording.

    The message is one line: what is wrong and what to do about it.

    >>> str(RecordingError("demo.txt: not a Rerun recording; pass an .rrd file"))
    'demo.txt: not a Rerun recording; pass an .rrd file'
    """
