# The L3 nodes' parameters for experiment humanoid: `l3 params humanoid` writes this file.
/**/source/sim:
  ros__parameters: {service_introspection: contents, domain: acrobot}
/**/target/sim:
  ros__parameters: {service_introspection: contents, domain: humanoid}
/**/casebase/casebase:
  ros__parameters: {service_introspection: contents}
/**/mapper/mapper:
  ros__parameters:
    service_introspection: contents
    learning_rate: 0.9
    bias: -0.01
    iterations: 20000
    activation: code
    parallel: 50
    source_consequences: [3]
    target_consequences: [2]
    after_reset: start
/**/agent/agent:
  ros__parameters: {service_introspection: contents}
