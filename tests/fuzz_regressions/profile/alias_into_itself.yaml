profile: t
variants: &v
  baseline: {run: *v}
scenes: []
