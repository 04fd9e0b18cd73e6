"""Helpers the tests share: the toy benchmark and the tiny exported model (not product code)."""
