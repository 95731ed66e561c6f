# tests land here with their module
