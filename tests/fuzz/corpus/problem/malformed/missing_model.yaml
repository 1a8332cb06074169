name: no_model
quadriceps: {force: 1}
