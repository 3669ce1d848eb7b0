"""File formats: the measurement and estimate CSVs that `cbgraph estimate` and `cbgraph run`
share."""
