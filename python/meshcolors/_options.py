"""Options plus keyword overrides, the way sample(), pack() and convert() take them."""


def options_with(cls, options, overrides: dict):
    """`options` (an instance of cls, or None for cls's defaults) with `overrides` applied, as
    a new instance: the caller's object is never changed. ValueError on unknown names or bad
    values (the bound option classes validate every assignment)."""
    if options is None:
        return cls(**overrides)
    if not isinstance(options, cls):
        raise ValueError(f"options must be a meshcolors.{cls.__name__} or None, not {type(options).__name__}")
    return options.replace(**overrides)


def check_progress(progress):
    """None or a callable, else ValueError (not a TypeError from deep inside the call)."""
    if progress is not None and not callable(progress):
        raise ValueError(f"progress must be a callable or None, not {type(progress).__name__}")
    return progress
