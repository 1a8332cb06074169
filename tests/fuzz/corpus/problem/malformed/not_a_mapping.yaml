# error-line: 3
---
- a
- b
