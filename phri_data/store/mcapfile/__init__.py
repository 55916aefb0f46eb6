"""MCAP files at the record level, independent of the dataset layout: record access that survives
corrupt lengths (`records`), the one walk over a file's records, fast on the happy path and able
to resynchronise after damage (`walk`), and its users: a fast damage-tolerant scanner (`scan`), a
structural check that tells damage from policy (`check`), rebuilding damaged files (`recovery`)
and decoding a session back into the record types (`decode`)."""
