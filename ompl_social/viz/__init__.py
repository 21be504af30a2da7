"""Figures (matplotlib, imported only when drawing): scenes, plans, cruises."""
