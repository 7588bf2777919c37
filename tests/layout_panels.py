"""The panels of a Foxglove layout (its JSON, any depth), for the layout tests."""


def layout_panels(layout) -> list[dict]:
    """Every ``{"type": "panel", ...}`` mapping of ``layout``, in document order."""
    if isinstance(layout, dict):
        found = [layout] if layout.get("type") == "panel" else []
        return found + [p for v in layout.values() for p in layout_panels(v)]
    if isinstance(layout, list):
        return [p for v in layout for p in layout_panels(v)]
    return []
