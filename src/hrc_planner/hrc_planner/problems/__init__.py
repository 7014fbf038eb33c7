"""Benchmark and test POMDPs on the DESPOT model interface."""
