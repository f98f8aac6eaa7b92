"""Zenoh service plumbing: configuration, message codec, request/reply, liveliness, launching."""
