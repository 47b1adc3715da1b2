# tests for dem/
