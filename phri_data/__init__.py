"""phri-data: record, replay-evaluate and browse physical human-robot interaction sessions.

From Python: `phri_data.api`, the functions the `phri` commands run (docs/tutorial.md); for
plug-in authors: `phri_data.testing`, the learner and human contract checks (docs/plugins.md).
Neither is imported here: ``import phri_data`` (and so ``phri --help``) stays cheap.
"""

from phri_data.errors import PhriDataError

__version__ = "0.1.0"

__all__ = ["PhriDataError", "__version__"]
