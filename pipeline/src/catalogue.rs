//! The bundled objects of assets/objects.json: name -> mesh file and Table I tasks.
