"""Reports: the paper's figures, index.html, the GIF animation and the real handover."""
