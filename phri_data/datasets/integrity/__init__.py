"""`phri dataset verify` and `phri dataset repair`: the cheap checks every dataset command runs
first (`checks`, `manifest_check`), the full verification (`verify`, `verify_tables`) and the
repair that rebuilds MCAPs and regenerates tables from them (`repair`, `repair_files`,
`repair_tables`, `regenerate`)."""
