import sys
from pathlib import Path

# the shared test fixtures (tests/fixtures) import as `fixtures`
sys.path.insert(0, str(Path(__file__).parent))
