"""The storage layer every writer and reader goes through: atomic writes (`atomic`), the
dataset manifest (`manifest`), the MCAP record layer (`mcapfile`: scan, check, recovery,
decode) and the Parquet table schemas and writers (`tables`, `dataset_tables`,
`feedback_tables`)."""
