"""Runs read back from their bags (and an offline run written as one): the run description a
bag carries, the one sampled-bag reader, and each plant kind's read-back. No ROS here."""
