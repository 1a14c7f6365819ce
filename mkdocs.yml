# The documentation site: ./acrv docs (mkdocs build --strict: every warning is an error;
# tests/test_docs_site.py builds it the same way).
site_name: ACRV re-entry GNC on ROS 2
site_description: Open flight software and a 6-DOF simulator for a low lift/drag re-entry capsule
docs_dir: docs
site_dir: site
theme:
  name: readthedocs
  navigation_depth: 3
markdown_extensions:
  - toc:
      permalink: true
  - tables
  - fenced_code
validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          # static analysis (griffe): nothing is imported, so acrv_msgs and rclpy are not needed
          paths: [ros2_ws/src/acrv_gnc, ros2_ws/src/acrv_sim]
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 2
            members_order: source
            show_signature_annotations: true
            separate_signature: true
nav:
  - Home: index.md
  - User guide: user_guide.md
  - Tutorial: tutorials.md
  - The graph and the step protocol: graph.md
  - The nominal entry: nominal_entry.md
  - GNC:
      - The GNC and its departures from the paper: gnc.md
      - "Guidance: departures from the paper": guidance.md
      - Navigation from sensors: navigation.md
      - Design facts and sources: design.md
      - Conventions: conventions.md
      - The flight-software node contract: node_contract.md
      - "Your own node: the example package": own_node.md
  - The plant:
      - The 6-DOF simulator: plant.md
      - Aerodynamics: aerodynamics.md
      - Environment: environment.md
      - Mass properties: mass_properties.md
  - Monte Carlo:
      - Campaigns and results: montecarlo.md
      - Qualification procedure: qualification.md
  - Benchmarks: benchmarks.md
  - Known limitations: limitations.md
  - API reference:
      - Overview: api/index.md
      - "acrv_gnc: attitude, modulator, reference": api/gnc_attitude.md
      - "acrv_gnc: guidance": api/gnc_guidance.md
      - "acrv_gnc: navigation": api/gnc_navigation.md
      - "acrv_gnc: schedule, messages, nodes": api/gnc_infrastructure.md
      - "acrv_sim.api: the notebook API": api/sim_api.md
      - "acrv_sim: plant, configuration, campaigns, recording": api/sim.md
