"""Benchmarks that span packages: ``bench serve`` drives a server through the client and
compares it with the same calls to the models in-process."""
