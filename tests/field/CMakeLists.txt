# tests for field/
