"""Simulated sessions into datasets: the session loop (`session`), its setup (`setup`), the MCAP
writer and recording of whole datasets (`record`), on the storage layer `phri_data.store`."""
