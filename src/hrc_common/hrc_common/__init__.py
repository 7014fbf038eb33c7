"""Plumbing every hrc node shares (pure Python; rclpy is imported only where a node runs)."""
