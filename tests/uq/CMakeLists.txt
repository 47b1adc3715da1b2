# tests for uq/
