"""Shared test support: probes on the DDS graph, scripted action servers, launch-file loaders."""
