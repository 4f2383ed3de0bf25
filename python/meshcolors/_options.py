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
