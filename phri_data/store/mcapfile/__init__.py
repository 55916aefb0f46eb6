"""MCAP files at the record level, independent of the dataset layout: a fast damage-tolerant
scanner (`scan`), record access that survives corrupt lengths (`records`), a structural check
(`check`), rebuilding damaged files (`recovery`) and decoding a session back into the record
types (`decode`)."""
