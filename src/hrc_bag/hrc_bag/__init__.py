"""hrc_bag: rosbag2-compatible MCAP bags: read and write them (hrc_bag.bag), record and replay
topics (the record and play nodes)."""
