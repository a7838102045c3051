"""Soft Actor-Critic with the cross-sensory encoder, in pure JAX."""
