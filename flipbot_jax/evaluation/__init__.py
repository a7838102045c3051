"""Evaluation: the paper's protocols on any backend, the policies, the experiment table."""
