map: [
