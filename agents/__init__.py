"""What the tracker is and does, whichever world it runs in."""
