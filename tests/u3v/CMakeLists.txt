# tests/u3v: filled in by its module's work (see docs/architecture.md).
