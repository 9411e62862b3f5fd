"""Topologies as data: which instances, with which parameters, feed which."""
