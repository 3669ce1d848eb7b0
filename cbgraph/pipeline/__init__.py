"""Pipelines: `offline` runs a recording through the front end, the estimators and the sinks."""

__all__: list[str] = []
