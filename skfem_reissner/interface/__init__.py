"""Distributed contact: laws, pairing of the layers' points, the interface
object of a model and its compiled passes."""
