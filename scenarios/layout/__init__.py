"""Table layouts: the setups (seats, spots, placement regions), reach and clearance checks, the typed task instance."""
