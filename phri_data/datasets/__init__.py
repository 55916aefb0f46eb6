"""Operations on finished datasets: open and read (`reader`), `info`, SQL (`sql`, `query`),
`merge` and `split` (`merge`, `subset`), and `integrity` (`phri dataset verify` / `repair`).
The storage they read and write through is `phri_data.store`."""
