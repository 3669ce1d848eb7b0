"""Results out: the ROS 2 bag of estimates (`bag_writer`). CSVs are `cbgraph.io.csv_files`."""

__all__: list[str] = []
