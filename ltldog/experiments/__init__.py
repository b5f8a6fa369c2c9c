"""Profiles, the artifact cache and (later) evaluation runners and aggregation."""
