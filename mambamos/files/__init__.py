"""Files both packages write and read: atomic writes, bounded reads of regular files."""
