"""Writers: result dicts -> tables, JSON and other formats.  Nothing here computes."""
